"""The sample periods a static law needs at rest: rules on dt from the sampled loop's linearisation, exact.

The generated ``step`` computes the law at x_k and the caller holds its command
for dt. Where the plant's field has no linear part at rest (A = df/dx(0, u(0)) =
0: the rigid body's drift is quadratic), the sampled map x_k -> x_{k+1} has the
Jacobian

    M = e^(A dt) + (int_0^dt e^(A s) ds) B K = I + dt J     at rest,

with B = df/du and K = du/dx there, and J = B K the continuous closed loop's
Jacobian at rest. An eigenvalue lambda of J is the eigenvalue 1 + dt lambda of M.
A real lambda = -r < 0 is inside the unit circle iff dt r < 2; past it (dt r > 2)
M has an eigenvalue below -1 and rest is an unstable fixed point of the sampled
loop (Lyapunov's indirect method for maps), whatever the law's higher-order
terms. So ``dt r < 2`` is **necessary** for the sampled loop to settle at rest
from the states near it. It is not sufficient: a zero eigenvalue of J (the
unactuated axis: its rate is drained by the coupling, a nonlinear effect) is an
eigenvalue 1 of M, on which the linearisation decides nothing. At the edge
dt r = 2 (an eigenvalue -1) the linearisation decides nothing either; the rule
refuses it too.

Each rule is a `DtRule`: r a monomial c * prod p^k of positive parameters with
rational powers, the rule ``(dt r)^q < 2^q`` raised to the least q that makes
every power an integer, so that Python and C decide it with the same IEEE
products in the same order (``c^3 dt^3 < 8 eps`` for fast-steering's r =
c / eps^(1/3)).

A law with controller states xi (an update law xi' = g(x, xi)) is sampled as the
C samples it: u_k = u(x_k, xi_k) held over dt, and xi advanced by the step's
integrator (`design.discretize`, RK4 by default) with x_k held. At a rest point
(0, xi*) (u = 0 and g = 0 there; for the adaptive laws a family of them, every
value of the estimates), with J = [[B Kx, B Kxi], [Gx, Gxi]] the continuous
closed loop's Jacobian, the sampled map's Jacobian is

    M = [[I + dt B Kx, dt B Kxi], [rows of the integrator's step on xi' = Gx dx + Gxi xi]],

computed exactly by running the integrator on the linear update (RK4: xi_next =
R(dt Gxi) xi + dt phi(dt Gxi) Gx dx, R its stability polynomial). Its
characteristic polynomial det(z I - M) is factored over the rationals in z, dt
and the parameters (a parameter under a fractional power p^(k/L) written t^L,
the denominator cleared). A factor z - 1 is the family of rest points (or x3's
neutral axis) and gives no rule. Every other factor, divided by its leading
coefficient in z, must be a polynomial Q(z, h) in h = dt r alone, r a monomial
of positive parameters with rational powers (r = 1 when no parameter enters
it). The candidates for the ends of its stable set (every root strictly inside
the unit circle) are the positive real roots of the resultant of Q(z, h) and
z^n Q(1/z, h), the h at which a root meets the circle, exact algebraic numbers;
whether each interval between them is stable is decided at one interior point
(the roots to 30 digits). When the stable set is (0, h*), h* the first
candidate, the rule is ``(dt r)^q < h*^q``, its constant the largest single-
precision number at most h*^q (exact when h*^q is one, as 2 is), so that it
refuses at most a float ulp of stable dt below the edge and admits none past it.
A factor stable for no h > 0 makes rest unstable for every dt (`unstable`: an
update built to push); a stable set that is not one interval from 0, or a root
on the unit circle for every h (the resultant is 0), gives no rule and says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, reduce

import numpy as np
import sympy as sp

from ..discretize import METHODS
from ..rules import _number  # the literal a Rule prints, for Python, C and people alike
from ..text import fmt

__all__ = ["DtRule", "DtRules", "dt_rules", "known_dt_rules"]


def _power(name: str, k: int) -> str:
    return name if k == 1 else f"{name}^{k}"


@dataclass(frozen=True)
class DtRule:
    """``dt^q * prod(lhs) < const * prod(rhs)``, each side a tuple of (parameter name, integer power >= 1).

    ``edge`` says the same for people as dt < 2 / r (``dt < 2 eps^(1/3) / c``).
    """

    q: int
    lhs: tuple
    rhs: tuple
    const: float
    edge: str

    def __post_init__(self):
        if not (isinstance(self.q, int) and self.q >= 1):
            raise ValueError(f"a dt rule's power of dt is an integer >= 1, got {self.q!r}")
        for side in (self.lhs, self.rhs):
            if not all(isinstance(n, str) and isinstance(k, int) and k >= 1 for n, k in side):
                raise ValueError(f"a dt rule's sides are (name, power >= 1) pairs, got {side!r}")
        if not (math.isfinite(self.const) and self.const > 0):
            raise ValueError(f"a dt rule's constant is finite and > 0, got {self.const!r}")

    @property
    def names(self) -> tuple:
        return tuple(n for n, _ in self.lhs + self.rhs)

    def _factors(self, side):
        return [n for n, k in side for _ in range(k)]

    def text(self) -> str:
        left = " ".join([_power(n, k) for n, k in self.lhs] + [_power("dt", self.q)])
        right = " ".join(([] if self.const == 1 and self.rhs else [_number(self.const)])
                         + [_power(n, k) for n, k in self.rhs])
        return f"{left} < {right}"

    def _sides(self, values, dt) -> tuple:
        left = dt
        for _ in range(self.q - 1):
            left = left * dt
        for n in self._factors(self.lhs):
            left = left * values[n]
        right = self.const
        for n in self._factors(self.rhs):
            right = right * values[n]
        return left, right

    def holds(self, values, dt: float) -> bool:
        """Decided as the C decides it: the same products, left to right (NaN fails)."""
        left, right = self._sides({n: float(v) for n, v in values.items()}, float(dt))
        return bool(left < right)

    def c_condition(self, index, dt: str = "dt", var: str = "v") -> str:
        """The rule as a C condition on ``var[i]`` and ``dt`` (the constant typed for the working precision)."""
        def product(factors):  # parenthesised when a product (MISRA C:2012 rule 12.1)
            return " * ".join(factors) if len(factors) == 1 else f"({' * '.join(factors)})"

        left = product([dt] * self.q + [f"{var}[{index[n]}]" for n in self._factors(self.lhs)])
        right = product([f"(rbsteer_real){_number(self.const)}"] + [f"{var}[{index[n]}]"
                                                                     for n in self._factors(self.rhs)])
        return f"{left} < {right}"

    def dt_max(self, values) -> float:
        """The rule's edge at ``values``: the dt below which it holds (computed in double, for people)."""
        left, right = self._sides(values, 1.0)
        return (right / left) ** (1.0 / self.q)

    def violation(self, values, dt: float, what: str = "dt") -> str:
        return (f"{what} = {dt!r} s breaks the sampling rule {self.edge} (= {self.dt_max(values):.6g} s here; "
                f"written {self.text()}): past it the sampled loop's Jacobian at rest has an eigenvalue outside "
                "the unit circle, so rest is unstable")


@dataclass(frozen=True)
class DtRules:
    """What the linearisation at rest gives: the rules (empty when none is needed or none was derived), the
    eigenvalues of J (static laws), ``how`` (the derivation, for the ledger's evidence), and ``reason``: why no
    rule was derived (None when derived), or, with ``unstable``, what makes rest unstable for every dt."""

    rules: tuple
    eigenvalues: tuple = ()
    jacobian: object = None
    reason: str | None = None
    unstable: str | None = None
    how: str = ""

    @property
    def derived(self) -> bool:
        return self.reason is None and self.unstable is None


def _monomial(r, names, positive):
    """(coefficient, {name: rational power}) of r = c prod p^k over the vector's positive parameters, or None."""
    coeff, factors = r.as_coeff_mul()
    if not (coeff.is_Rational and coeff > 0):
        return None
    powers = {}
    for f in factors:
        base, k = f.as_base_exp()
        if not (isinstance(base, sp.Symbol) and base in positive and k.is_Rational):
            return None
        powers[names[base]] = powers.get(names[base], 0) + k
    return coeff, {n: k for n, k in powers.items() if k != 0}


def _rule(r, names, positive) -> DtRule | None:
    mono = _monomial(r, names, positive)
    if mono is None:
        return None
    coeff, powers = mono
    q = reduce(math.lcm, (int(k.q) for k in powers.values()), 1)
    const = (sp.Integer(2) / coeff) ** q
    lhs = tuple((n, int(k * q)) for n, k in sorted(powers.items()) if k > 0)
    rhs = tuple((n, int(-k * q)) for n, k in sorted(powers.items()) if k < 0)
    return DtRule(q, lhs, rhs, float(const), f"dt < {_edge(str(sp.Integer(2) / coeff), powers)}")


def _edge(const: str, powers) -> str:
    """h* / r for people, ``const`` the text of h*: ``2 eps^(1/3) / c``."""
    def power(n, k):
        return n if k == 1 else f"{n}^{k}" if k.q == 1 else f"{n}^({k})"

    top = [power(n, -k) for n, k in sorted(powers.items()) if k < 0]
    bottom = [power(n, k) for n, k in sorted(powers.items()) if k > 0]
    num = " ".join(([] if const == "1" and top else [const]) + top)
    return f"{num} / {' '.join(bottom)}" if len(bottom) == 1 else f"{num} / ({' '.join(bottom)})" if bottom else num


@cache
def dt_rules(design, method: str = "rk4") -> DtRules:
    """The rules on dt the sampled loop of ``design`` needs at rest, its controller states advanced by
    ``method`` (a key of `design.discretize.METHODS`; see the module docstring)."""
    from ..symbolic import closed_loop

    if method not in METHODS:
        raise ValueError(f"unknown integrator {method!r} (one of {', '.join(METHODS)})")
    try:
        cl = closed_loop(design)
        return _derive_stateful(design, cl, method) if design.xi_names else _derive(design, cl)
    except Exception as exc:  # a law SymPy cannot differentiate at rest: no rule, and why
        from ..claim import reason

        return DtRules((), reason=f"the linearisation at rest was not computed ({reason(exc)})")


def _plant_refusal(design, cl) -> str | None:
    """Why the sampled map's x-rows at rest are not x + dt B u (None when they are: no linear part at rest)."""
    x = list(cl.s.x)
    u = sp.symbols(f"_u0:{len(cl.u)}", real=True)
    drift = sp.Matrix([sp.sympify(v) for v in design.plant.dynamics(x, list(u), cl.p)])
    at_rest = {**dict.fromkeys(x, sp.Integer(0)), **dict.fromkeys(u, sp.Integer(0))}
    A = drift.jacobian(x).xreplace(at_rest).applyfunc(sp.simplify)
    if any(drift.xreplace(at_rest)) or any(A):
        return (f"the plant's field at rest is not free of linear terms (A = {fmt(A)}): the sampled map's "
                "Jacobian is not I + dt J")
    return None


def _rows(m) -> str:
    return "[" + ", ".join("[" + ", ".join(fmt(v) for v in row) + "]" for row in m.tolist()) + "]"


def _derive(design, cl) -> DtRules:
    x = list(cl.s.x)
    rest = dict.fromkeys(x, sp.Integer(0))
    u0 = [sp.simplify(v.xreplace(rest)) for v in cl.u]
    if any(v != 0 for v in u0):
        return DtRules((), reason=f"the law's command at rest is {fmt(sp.Matrix(u0).T)}, not 0")
    refusal = _plant_refusal(design, cl)
    if refusal:
        return DtRules((), reason=refusal)
    J = cl.field.jacobian(x).xreplace(rest).applyfunc(sp.simplify)
    eig = J.eigenvals()
    names = {s: n for n, s in cl.s.params.items() if isinstance(s, sp.Symbol)}
    vector = set(design.vector_names)
    positive = {s for s, n in names.items() if n in vector and s.is_positive}
    rules, values = [], tuple(sp.simplify(lam) for lam in eig)
    how = (f"exact: the plant's field has no linear part at rest, so the sampled map's Jacobian there is "
           f"I + dt J with J = {_rows(J)} (the closed loop's, symbolic parameters), eigenvalues "
           + ", ".join(fmt(v) for v in values))
    for lam in values:
        if lam == 0:
            continue
        re = sp.re(lam)
        if re.is_positive or (re.is_zero and lam != 0):
            return DtRules((), values, J, how=how, unstable=(f"the closed loop's Jacobian at rest has the eigenvalue "
                                                             f"{fmt(lam)}, with Re >= 0 and not 0: 1 + dt lambda "
                                                             "is outside the unit circle for every dt > 0"))
        r = sp.simplify(-lam)
        if not (r.is_positive and lam.is_real):
            return DtRules((), values, J, how=how, reason=(f"the eigenvalue {fmt(lam)} is not shown real and negative "
                                                  "for every value the rules allow; no rule is derived"))
        rule = _rule(r, names, positive)
        if rule is None:
            return DtRules((), values, J, how=how, reason=(f"the eigenvalue {fmt(lam)} is not a monomial of positive "
                                                  "parameters of the C's vector; no rule is derived"))
        if rule not in rules:
            rules.append(rule)
    return DtRules(tuple(rules), values, J, how=how)


def _rest_point(cl):
    """The controller states at rest (x = 0): {xi: value} with the free ones absent (a family), or a reason."""
    x, xi = list(cl.s.x), list(cl.s.xi)
    rest = dict.fromkeys(x, sp.Integer(0))
    eqs = [sp.simplify(sp.sympify(v).xreplace(rest)) for v in list(cl.u) + list(cl.xi_dot)]
    if not any(eqs):
        return {}
    sols = sp.solve(eqs, xi, dict=True)
    if len(sols) != 1:
        return (f"the law's rest states (u = 0 and xi' = 0 at x = 0: {fmt(eqs)} = 0) are "
                + ("none" if not sols else f"{len(sols)} separate families") + ", not one")
    return sols[0]


def _map(cl, J, method):
    """The sampled map's Jacobian at rest, dt a symbol: the x-rows x + dt B K, the xi-rows the integrator's step."""
    nx, nxi = len(cl.s.x), len(cl.s.xi)
    dt = sp.Symbol("dt", positive=True)
    dz = sp.Matrix(sp.symbols(f"_d0:{nx + nxi}", real=True))
    dx = dz[:nx, :]
    Gx, Gxi = J[nx:, :nx], J[nx:, nx:]
    x_next = dx + dt * (J[:nx, :] * dz)
    xi_next = METHODS[method](lambda q: tuple(Gx * dx + Gxi * sp.Matrix(q)), tuple(dz[nx:, :]), dt)
    M = sp.Matrix(list(x_next) + [sp.expand(v) for v in xi_next]).jacobian(list(dz))
    return M, dt


def _factors(charpoly, z, dt):
    """The irreducible factors (with multiplicity) of the characteristic polynomial over the rationals, in z, dt
    and the parameters, and {t: (p, L)}: each parameter p that enters with fractional powers p^(k/L) written
    t^L (t = p^(1/L) > 0), so that the numerator is a polynomial. Its denominator (a product of parameters) and
    the factors free of z move no root."""
    subs, roots = {}, {}
    for p in sorted(charpoly.free_symbols - {z, dt}, key=str):
        L = reduce(math.lcm, (int(a.exp.q) for a in charpoly.atoms(sp.Pow) if a.base == p and a.exp.is_Rational), 1)
        if L > 1:
            t = sp.Symbol(f"_{p.name}_root{L}", positive=True)
            subs[p], roots[t] = t**L, (p, L)
    num, _ = sp.fraction(sp.together(charpoly.xreplace(subs)))
    gens = [z, dt] + sorted(num.free_symbols - {z, dt}, key=str)
    _, factors = sp.Poly(num, *gens).factor_list()
    return [(f.as_expr(), m) for f, m in factors], roots


def _scaled(f, z, dt, names, positive, scale=None):
    """``f`` as Q(z, h) with h = dt r, r = prod p^w a monomial of positive vector parameters: (Q, h, {name: w}),
    or None when f is not a polynomial in dt r alone. ``scale``: {name: L} for the parameters written as t^L
    (`_factors`), whose weights are then w / L in the parameter itself."""
    scale = scale or {}
    syms = sorted(f.free_symbols - {z, dt}, key=str)
    if not all(s in positive for s in syms):
        return None
    lead = sp.Poly(f, z).LC()  # a product of parameters: the factors' leading terms multiply to the denominator's
    if dt in lead.free_symbols:
        return None
    h = sp.Symbol("h", positive=True)
    weights = {}
    terms = sp.Integer(0)
    for term in sp.Add.make_args(sp.expand(f / lead)):
        coeff, rest = term.as_coeff_Mul()
        powers = {b: k for b, k in rest.as_powers_dict().items() if b != 1}
        a_z, a_dt = powers.pop(z, 0), powers.pop(dt, 0)
        if not (coeff.is_Rational and all(k.is_Rational for k in powers.values()) and set(powers) <= set(syms)):
            return None
        if a_dt == 0 and any(powers.values()):
            return None
        for s in syms:
            w = sp.Rational(powers.get(s, 0)) / a_dt if a_dt else None
            if w is not None and weights.setdefault(s, w) != w:
                return None
        terms += coeff * z**a_z * h**a_dt
    return sp.expand(terms), h, {names[s]: w / scale.get(names[s], 1) for s, w in weights.items() if w != 0}


def _max_modulus(Q, z, h, hv) -> float:
    roots = sp.Poly(Q.xreplace({h: hv}), z).nroots(n=30)
    return max(abs(complex(r)) for r in roots)


def _stable_interval(Q, z, h):
    """The h* of (0, h*), the set of h > 0 where every root of Q(z, h) is strictly inside the unit circle:
    ('edge', h*) exact (a rational or a CRootOf), ('never', text: stable for no h), ('always', None),
    ('split', text: the stable h are not one interval from 0) or ('marginal', text: a root on the circle for every
    h). The candidates for the ends are exact; which intervals between them are stable is decided at one interior
    point each, the roots computed to 30 digits."""
    P = sp.Poly(Q, z)
    n = P.degree()
    rev = sp.expand(z**n * Q.xreplace({z: 1 / z}))
    res = sp.Poly(sp.resultant(Q, rev, z), h)
    if res.is_zero:
        return "marginal", (f"{fmt(Q)} = 0 and its reversal share a root for every h (a root on the unit circle, "
                            "or a pair z, 1/z): the linearisation decides nothing there")
    cands = sorted((r for r in set(sp.real_roots(sp.sqf_part(res))) if r > 0), key=lambda r: float(r))
    edges = [float(r) for r in cands]  # the sample points below need not be exact: one per interval
    points = [sp.Rational(1)] if not cands else (
        [sp.Rational(edges[0] / 2)] + [sp.Rational((a + b) / 2) for a, b in zip(edges, edges[1:])]
        + [sp.Rational(edges[-1] + 1)])
    stable = [_max_modulus(Q, z, h, p) < 1 for p in points]
    if not any(stable):
        return "never", f"a root of {fmt(Q)} = 0 is not inside the unit circle for any h > 0"
    if not stable[0]:
        return "split", (f"the roots of {fmt(Q)} = 0 are not all inside the unit circle for small h but are for "
                         "some larger h")
    if not cands:
        return "always", None
    if any(stable[1:]):
        return "split", f"the roots of {fmt(Q)} = 0 are inside the unit circle again past h = {edges[0]:.6g}"
    return "edge", cands[0]


def _float32_below(v) -> float:
    """The largest single-precision number below the exact ``v`` (``v`` itself when it is one)."""
    if v.is_Rational and sp.Rational(float(np.float32(float(v)))) == v:
        return float(v)
    f = np.float32(float(sp.N(v, 30)))
    while sp.Rational(float(f)) >= v:
        f = np.nextafter(f, np.float32(0))
    return float(f)


def _ordinal(k: int) -> str:
    return {1: "first", 2: "second", 3: "third"}.get(k, f"{k}th")


def _number_text(v) -> str:
    return str(v) if v.is_Integer else f"{float(sp.N(v, 30)):.6g}"


def _scaled_rule(edge, weights) -> DtRule:
    q = reduce(math.lcm, (int(k.q) for k in weights.values()), 1)
    lhs = tuple((n, int(k * q)) for n, k in sorted(weights.items()) if k > 0)
    rhs = tuple((n, int(-k * q)) for n, k in sorted(weights.items()) if k < 0)
    const = _float32_below(edge**q)
    if not (math.isfinite(const) and const > 0):
        raise ValueError(f"the edge {sp.N(edge, 6)}^{q} is outside single precision's range")
    return DtRule(q, lhs, rhs, const, f"dt < {_edge(_number_text(edge), weights)}")


def _derive_stateful(design, cl, method) -> DtRules:
    point = _rest_point(cl)
    if isinstance(point, str):
        return DtRules((), reason=point)
    refusal = _plant_refusal(design, cl)
    if refusal:
        return DtRules((), reason=refusal)
    x, xi = list(cl.s.x), list(cl.s.xi)
    at = {**dict.fromkeys(x, sp.Integer(0)), **point}
    J = cl.field.jacobian(x + xi).xreplace(at).applyfunc(sp.simplify)
    family = [v for v in xi if v not in point]
    rest = ", ".join([f"{v} = {fmt(point[v])}" for v in xi if v in point]
                     + ([f"{', '.join(map(str, family))} any"] if family else []))
    if J.free_symbols & set(family):
        return DtRules((), jacobian=J, reason=(f"the Jacobian at the rest states (x = 0, {rest}) depends on the "
                                               "controller state there: no rule on the parameters alone"))
    names = {s: n for n, s in cl.s.params.items() if isinstance(s, sp.Symbol)}
    if "dt" in names.values() or "z" in names.values():
        return DtRules((), jacobian=J, reason="a parameter is named dt or z, the derivation's own symbols")
    M, dt = _map(cl, J, method)
    z = sp.Symbol("z")
    factors, roots = _factors(M.charpoly(z).as_expr(), z, dt)
    vector = set(design.vector_names)
    positive = {s for s, n in names.items() if n in vector and s.is_positive}
    positive |= {t for t, (s, _) in roots.items() if s in positive}
    names.update({t: names[s] for t, (s, _) in roots.items()})
    scale = {names[t]: L for t, (_, L) in roots.items()}
    how = (f"exact: at rest (x = 0, {rest}) the continuous closed loop's Jacobian is J = {_rows(J)}; with u held "
           f"and the controller states advanced by {method} (x held), the sampled map's characteristic polynomial "
           f"det(z I - M) factors as " + " * ".join(f"({fmt(f)})" + (f"^{m}" if m > 1 else "") for f, m in factors
                                                     if z in f.free_symbols))
    rules, parts = [], []
    for k, (f, _) in enumerate(factors, 1):
        if z not in f.free_symbols or sp.expand(f - (z - 1)) == 0 or sp.expand(f + (z - 1)) == 0:
            continue
        scaled = _scaled(f, z, dt, names, positive, scale)
        if scaled is None:
            return DtRules((), jacobian=J, how=how, reason=(f"the factor {fmt(f)} is not a polynomial in dt times "
                                                            "one monomial of positive parameters; no rule is "
                                                            "derived"))
        Q, h, weights = scaled
        kind, edge = _stable_interval(Q, z, h)
        r = " ".join(_power(n, w) if w.q == 1 else f"{n}^({w})" for n, w in sorted(weights.items()))
        named = f"{fmt(Q)} = 0 in h = {'dt ' + r if r else 'dt'}" if len(fmt(Q)) < 120 else \
            f"the {_ordinal(k)} factor, in h = {'dt ' + r if r else 'dt'},"
        if kind == "never":
            return DtRules((), jacobian=J, how=how, unstable=f"{edge} (h = {'dt ' + r if r else 'dt'}): rest is "
                                                              "unstable for every dt")
        if kind == "split":
            return DtRules((), jacobian=J, how=how, reason=f"{edge}: the stable dt are not one interval from 0")
        if kind == "marginal":
            return DtRules((), jacobian=J, how=how, reason=edge)
        if kind == "always":
            parts.append(f"{named} has its roots inside the unit circle for every h > 0")
            continue
        rule = _scaled_rule(edge, weights)
        exact = str(edge) if edge.is_Rational else (f"{sp.N(edge, 15)}, an algebraic number of degree "
                                                    f"{sp.degree(sp.minimal_polynomial(edge, h), h)}")
        parts.append(f"{named} has its roots inside the unit circle for h < {exact} (the first h > 0 at which a "
                     "root meets the circle; no interval past it is stable, each decided at an interior point)")
        if rule not in rules:
            rules.append(rule)
    how += "; " + "; ".join(parts) if parts else "; every other factor is z - 1"
    return DtRules(tuple(rules), jacobian=J, how=how)


@cache
def known_dt_rules(design, method: str = "rk4") -> DtRules:
    """`dt_rules` of ``design`` through rbsteer's cache folder (`design.cache`: keyed by the design's content,
    the checks' source and the libraries' versions, like its verdicts), without the Jacobian and eigenvalues:
    the rules, ``how``, ``reason`` and ``unstable``. The derivation takes up to two seconds for a law with
    controller states, and the ledger, the generator, the harness and ``simulate`` each need its rules; a
    cache entry that cannot be read is derived again, never trusted."""
    import json

    from ..cache import _key_or_none
    from ..cache_folder import cache_dir, enabled, write_entry

    k = _key_or_none(design, f"dt-rules {method}") if enabled() else None
    path = None if k is None else cache_dir() / f"{k}.json"
    if path is not None:
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
            if entry.get("key") == k:
                rules = tuple(DtRule(int(q), tuple((str(n), int(p)) for n, p in lhs),
                                     tuple((str(n), int(p)) for n, p in rhs), float(c), str(e))
                              for q, lhs, rhs, c, e in entry["rules"])
                return DtRules(rules, reason=entry["reason"], unstable=entry["unstable"], how=entry["how"])
        except Exception:  # missing, unreadable, truncated, tampered: derive again
            pass
    res = dt_rules(design, method)
    if path is not None:
        write_entry(path, {"key": k, "rules": [[r.q, r.lhs, r.rhs, r.const, r.edge] for r in res.rules],
                           "reason": res.reason, "unstable": res.unstable, "how": res.how})
    return DtRules(res.rules, reason=res.reason, unstable=res.unstable, how=res.how)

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
c / eps^(1/3)). Laws with controller states (an update law) are not derived:
their linearisation includes the update's RK4 step (and, for the adaptive laws,
an equilibrium of the estimates that is not isolated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, reduce

import sympy as sp

from ..rules import _number  # the literal a Rule prints, for Python, C and people alike
from ..text import fmt

__all__ = ["DtRule", "DtRules", "dt_rules"]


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
                f"written {self.text()}): past it the sampled loop's Jacobian at rest has an eigenvalue below -1, "
                "so rest is unstable")


@dataclass(frozen=True)
class DtRules:
    """What the linearisation at rest gives: the rules (empty when none is needed or none was derived), the
    eigenvalues of J, and ``reason``: why no rule was derived (None when derived), or, with ``unstable``, the
    eigenvalue that makes rest unstable for every dt."""

    rules: tuple
    eigenvalues: tuple = ()
    jacobian: object = None
    reason: str | None = None
    unstable: str | None = None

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
    return DtRule(q, lhs, rhs, float(const), f"dt < {_edge(sp.Integer(2) / coeff, powers)}")


def _edge(const, powers) -> str:
    """2 / r for people: ``2 eps^(1/3) / c``."""
    def power(n, k):
        return n if k == 1 else f"{n}^{k}" if k.q == 1 else f"{n}^({k})"

    top = [power(n, -k) for n, k in sorted(powers.items()) if k < 0]
    bottom = [power(n, k) for n, k in sorted(powers.items()) if k > 0]
    num = " ".join(([] if const == 1 and top else [str(const)]) + top)
    return f"{num} / {' '.join(bottom)}" if len(bottom) == 1 else f"{num} / ({' '.join(bottom)})" if bottom else num


@cache
def dt_rules(design) -> DtRules:
    """The rules on dt the sampled loop of ``design`` needs at rest (see the module docstring)."""
    from ..symbolic import closed_loop

    if design.xi_names:
        return DtRules((), reason=(f"the law has controller states ({', '.join(design.xi_names)}): the sampled "
                                   "loop's linearisation includes their update's RK4 step, which this check does "
                                   "not derive (it derives the rules of static laws)"))
    try:
        return _derive(design, closed_loop(design))
    except Exception as exc:  # a law SymPy cannot differentiate at rest: no rule, and why
        from ..claim import reason

        return DtRules((), reason=f"the linearisation at rest was not computed ({reason(exc)})")


def _derive(design, cl) -> DtRules:
    x = list(cl.s.x)
    rest = dict.fromkeys(x, sp.Integer(0))
    u0 = [sp.simplify(v.xreplace(rest)) for v in cl.u]
    if any(v != 0 for v in u0):
        return DtRules((), reason=f"the law's command at rest is {fmt(sp.Matrix(u0).T)}, not 0")
    u = sp.symbols(f"_u0:{len(cl.u)}", real=True)
    drift = sp.Matrix([sp.sympify(v) for v in design.plant.dynamics(x, list(u), cl.p)])
    at_rest = {**rest, **dict.fromkeys(u, sp.Integer(0))}
    A = drift.jacobian(x).xreplace(at_rest).applyfunc(sp.simplify)
    if any(drift.xreplace(at_rest)) or any(A):
        return DtRules((), reason=f"the plant's field at rest is not free of linear terms (A = {fmt(A)}): the "
                                  "sampled map's Jacobian is not I + dt J")
    J = cl.field.jacobian(x).xreplace(rest).applyfunc(sp.simplify)
    eig = J.eigenvals()
    names = {s: n for n, s in cl.s.params.items() if isinstance(s, sp.Symbol)}
    vector = set(design.vector_names)
    positive = {s for s, n in names.items() if n in vector and s.is_positive}
    rules, values = [], tuple(sp.simplify(lam) for lam in eig)
    for lam in values:
        if lam == 0:
            continue
        re = sp.re(lam)
        if re.is_positive or (re.is_zero and lam != 0):
            return DtRules((), values, J, unstable=(f"the closed loop's Jacobian at rest has the eigenvalue "
                                                    f"{fmt(lam)}, with Re >= 0 and not 0: 1 + dt lambda is "
                                                    "outside the unit circle for every dt > 0"))
        r = sp.simplify(-lam)
        if not (r.is_positive and lam.is_real):
            return DtRules((), values, J, reason=(f"the eigenvalue {fmt(lam)} is not shown real and negative "
                                                  "for every value the rules allow; no rule is derived"))
        rule = _rule(r, names, positive)
        if rule is None:
            return DtRules((), values, J, reason=(f"the eigenvalue {fmt(lam)} is not a monomial of positive "
                                                  "parameters of the C's vector; no rule is derived"))
        if rule not in rules:
            rules.append(rule)
    return DtRules(tuple(rules), values, J)

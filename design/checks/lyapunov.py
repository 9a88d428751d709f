"""Lyapunov checks: the V-dot identity, positivity of V, and the class of the claimed V-dot."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import sympy as sp

from .definite import Definiteness, classify
from .transcendental import is_rational, reduce_identity

__all__ = ["ErrorMap", "Identity", "error_map", "exact_identity", "identity", "positivity", "rational_identity",
           "vdot_class"]


@dataclass
class Identity:
    """Outcome of an exact identity check lhs == rhs."""

    holds: bool
    residual: sp.Expr  # expanded numerator of lhs - rhs
    conditions: list = field(default_factory=list)  # denominators that must be != 0
    via: str = ""  # how it was decided when the free symbols alone did not (the definitions used)
    decided: bool = True  # False: neither proved nor refuted (``method`` says why)
    domain: list = field(default_factory=list)  # worded conditions for roots of positive quantities
    method: str = ""  # how it was decided, for the non-rational case
    kind: str = "exact"  # exact, or numerical for a counterexample found at sampled points


def _denominator_factors(*exprs) -> list:
    out = []
    for e in exprs:
        den = sp.fraction(sp.together(e))[1]
        if den.free_symbols:
            # a factor nonzero by its symbols' assumptions (an inertia j1 > 0) is no condition
            out += [f for f in _factors(den) if f not in out and f.is_nonzero is not True]
    return out


def _factors(den) -> list:
    """The factors of a denominator: its irreducible factors if it is a polynomial, else the bases of
    its multiplicative terms (a rational power such as (x3**2 + eps**2)**(1/6) is nonzero where its base is)."""
    try:
        return [f for f, _ in sp.factor_list(den)[1]]
    except Exception:  # PolynomialError, or a transcendental base factor_list cannot handle
        return [sp.Pow(*t.as_base_exp()).base if t.is_Pow else t for t in sp.Mul.make_args(den)
                if t.free_symbols]


def written_denominators(*exprs) -> list:
    """Factors of every divisor as written (each base raised to a negative power), before any cancellation:
    x2*D/D is undefined where D = 0 even though it simplifies to x2."""
    out = []
    for e in exprs:
        for node in sp.preorder_traversal(sp.sympify(e)):
            if isinstance(node, sp.Pow) and node.exp.is_negative and node.base.free_symbols:
                for f in _factors(node.base):
                    if f not in out and f.is_nonzero is not True:
                        out.append(f)
    return out


def rational_identity(lhs, rhs) -> Identity:
    """Prove ``lhs == rhs`` for rational expressions: expand the numerator of the difference.

    The conditions are the factors of both sides' denominators: the identity is
    claimed only where both sides are defined.
    """
    diff = sp.together(sp.expand(lhs - rhs))
    residual = sp.expand(sp.fraction(diff)[0])
    return Identity(residual == 0, residual if residual == 0 else sp.factor(diff),
                    _denominator_factors(lhs, rhs))


def exact_identity(lhs, rhs) -> Identity:
    """``lhs == rhs``: `rational_identity` for rational functions, `reduce_identity` beyond them."""
    if is_rational(lhs) and is_rational(rhs):
        return rational_identity(lhs, rhs)
    red = reduce_identity(lhs, rhs)
    return Identity(red.holds, red.residual, red.conditions, decided=red.decided, domain=red.domain,
                    method=red.method, kind="numerical" if red.counterexample else "exact")


@cache
def identity(cl) -> Identity:
    """The claimed V-dot of a design against V-dot computed from its closed loop.

    On a free plant the derived quantities (J23, J31, J12) are first independent
    symbols; if the identity needs what ties them to the parameters (for the rigid
    body J23 + J31 + J12 + J23 J31 J12 = 0), it is decided again with their
    definitions substituted, and holds for every body when that residual vanishes.
    """
    claimed = cl.vdot_claimed_e.xreplace(cl.error_subs)
    res = exact_identity(cl.vdot, claimed)
    # The laws' own denominators, as written: where they vanish the closed loop is not defined at all.
    for f in written_denominators(*cl.u, *cl.xi_dot):
        if f not in res.conditions:
            res.conditions.append(f)
    defs = cl.s.definitions
    if defs:
        dead = [c for c in res.conditions if c.free_symbols & set(defs)
                and sp.expand(sp.fraction(sp.together(c.xreplace(defs)))[0]) == 0]
        if dead:
            return Identity(False, res.residual, res.conditions,
                            via=f"the closed loop divides by {', '.join(map(sp.sstr, dead))}, which is zero for "
                                "every plant once the derived quantities' definitions are substituted")
    if res.holds or not defs or not (res.residual.free_symbols & set(defs)):
        return res
    again = exact_identity(cl.vdot.xreplace(defs), claimed.xreplace(defs))
    if not again.holds:
        return again if not again.decided else res
    used = ", ".join(f"{k} = {sp.sstr(v)}" for k, v in defs.items() if k in res.residual.free_symbols)
    conds = again.conditions + [c for c in res.conditions if c not in again.conditions]
    return Identity(True, again.residual, conds, via=f"with the definitions {used} substituted",
                    domain=again.domain, method=again.method)


@dataclass
class ErrorMap:
    """How the error coordinates e relate to the state s = (x, xi)."""

    global_diffeo: bool  # e = E(s) has a unique everywhere-defined inverse
    inverse: dict | None  # state symbol -> expression in e (when global_diffeo)
    zero_set: list  # branches of {E(s) = 0} in the state, as dicts
    note: str


@cache
def error_map(cl) -> ErrorMap:
    """Decide whether the error map is a global change of coordinates, and where E = 0."""
    s, e = cl.s.state, cl.s.e
    zero = sp.solve(list(cl.error_map), list(s), dict=True) if cl.error_map else []
    if len(e) == len(s):
        sols = sp.solve([ei - Ei for ei, Ei in zip(e, cl.error_map)], list(s), dict=True)
        if len(sols) == 1 and len(sols[0]) == len(s):
            inv = sols[0]
            dens = [sp.fraction(sp.together(v))[1] for v in inv.values()]
            if all(not (d.free_symbols & set(e)) for d in dens):
                return ErrorMap(True, inv, zero, "the error map is a polynomial change of coordinates "
                                                 "with a polynomial inverse")
    return ErrorMap(False, None, zero, f"the {len(e)} error coordinates do not determine the "
                                       f"{len(s)} states")


@cache
def positivity(cl) -> tuple[Definiteness, ErrorMap]:
    """V positive definite (and radially unbounded) in e; and whether that carries to the state."""
    return classify(cl.V_e, cl.s.e, +1), error_map(cl)


@cache
def vdot_class(cl) -> Definiteness:
    """The claimed V-dot classified in the error coordinates."""
    return classify(cl.vdot_claimed_e, cl.s.e, -1)

"""Uniform ultimate boundedness from a V-dot with a constant forcing: V-dot <= -2 lam V + beta, exactly.

For V = sum v_i e_i^2 and a claimed V-dot = sum (-a_i e_i^2 + b_i e_i) (diagonal
quadratic forms, the shape of sigma-modification), every a_i > 0 gives, with
lam = min_i(a_i / v_i) / 4 (so that a_i - 2 lam v_i >= a_i / 2),

    V-dot + 2 lam V - beta = -sum (a_i - 2 lam v_i) (e_i - e_i*)^2 <= 0,
    beta = sum b_i^2 / (4 (a_i - 2 lam v_i)),

checked by expanding the difference; so V(t) <= max(V(0), beta / (2 lam)) for all
t and limsup V <= beta / (2 lam). A V-dot that does not decrease in some e_i
(a_i = 0: the paper's adaptive law in the parameter errors) has no such bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["UltimateBound", "ultimate_bound"]


@dataclass
class UltimateBound:
    holds: bool | None  # None: the form is not recognised
    lam: sp.Expr | None = None
    beta: sp.Expr | None = None
    bound: sp.Expr | None = None  # limsup V <= bound
    missing: tuple = ()  # coordinates in which V-dot does not decrease
    method: str = ""


def _diagonal(expr, e):
    """{i: (quadratic coefficient, linear coefficient)} or None if not a diagonal quadratic in e."""
    poly = sp.Poly(sp.expand(expr), *e)
    quad, lin = {}, {}
    for m, c in poly.terms():
        if sum(m) == 0:
            return None
        nz = [k for k, p in enumerate(m) if p]
        if len(nz) != 1 or m[nz[0]] > 2:
            return None
        (quad if m[nz[0]] == 2 else lin)[nz[0]] = c
    return {i: (quad.get(i, sp.Integer(0)), lin.get(i, sp.Integer(0))) for i in range(len(e))}


def ultimate_bound(V, vdot, e) -> UltimateBound:
    try:
        Vd, Dd = _diagonal(V, e), _diagonal(vdot, e)
    except sp.PolynomialError:
        return UltimateBound(None, method="V or V-dot is not a polynomial in the error coordinates")
    if Vd is None or Dd is None or any(Vd[i][1] != 0 for i in Vd):
        return UltimateBound(None, method="V and V-dot are not diagonal quadratic forms (plus linear terms in V-dot)")
    a = {i: -Dd[i][0] for i in Dd}
    missing = tuple(e[i] for i in a if a[i] == 0)
    if missing:
        return UltimateBound(False, missing=missing, method="V-dot does not decrease in every error coordinate")
    if not all(a[i].is_positive and Vd[i][0].is_positive for i in a):
        return UltimateBound(None, method="the signs of the coefficients are not fixed by the symbols' assumptions")
    # m stands for min_i(a_i / v_i): the square completes for any value of it, so check with a symbol
    m = sp.Dummy("m", positive=True)
    lam_m = m / 4
    beta = sum((Dd[i][1] ** 2 / (4 * (a[i] - 2 * lam_m * Vd[i][0])) for i in a), sp.Integer(0))
    centre = {e[i]: Dd[i][1] / (2 * (a[i] - 2 * lam_m * Vd[i][0])) for i in a}
    square = -sum(((a[i] - 2 * lam_m * Vd[i][0]) * (e[i] - centre[e[i]]) ** 2 for i in a), sp.Integer(0))
    ok = sp.expand(sp.together(vdot + 2 * lam_m * V - beta - square).as_numer_denom()[0]) == 0
    minimum = sp.Min(*[a[i] / Vd[i][0] for i in a])
    lam = minimum / 4
    return UltimateBound(bool(ok), lam, sp.factor(beta).xreplace({m: minimum}),
                         sp.factor(beta / (2 * lam_m)).xreplace({m: minimum}),
                         method="completing the square, checked by expansion")

"""Exact limits of the plant states when the error dynamics are linear and Hurwitz.

If e' = A e with A Hurwitz, a state whose rate is linear or quadratic in e has a
limit fixed by the initial state: for s' = q(e) = e^T Q e,

    s(inf) = s(0) + integral_0^inf e^T Q e dt = s(0) + e(0)^T P e(0),
    A^T P + P A = -Q   (the Lyapunov equation),

and for s' = c^T e, s(inf) = s(0) - c^T A^{-1} e(0). Everything is exact
(rational arithmetic); A is proved Hurwitz by solving A^T P + P A = -I and
checking P > 0 by Sylvester's criterion.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["LinearErrorDynamics", "StateLimit", "linear_error_dynamics", "lyapunov_equation", "state_limits"]


def lyapunov_equation(A: sp.Matrix, Q: sp.Matrix) -> sp.Matrix:
    """The symmetric P with A^T P + P A = -Q, solved exactly."""
    n = A.shape[0]
    syms = sp.symbols(f"p0:{n * (n + 1) // 2}")
    P = sp.zeros(n, n)
    k = 0
    for i in range(n):
        for j in range(i, n):
            P[i, j] = P[j, i] = syms[k]
            k += 1
    eqs = list(A.T * P + P * A + Q)
    sol = sp.solve(eqs, syms, dict=True)
    if len(sol) != 1:
        raise ValueError("the Lyapunov equation has no unique solution (A has eigenvalues summing to 0)")
    return P.xreplace(sol[0])


@dataclass
class LinearErrorDynamics:
    A: sp.Matrix
    inverse: dict  # state symbols solved in terms of e and the remaining (free) states
    hurwitz: bool


def linear_error_dynamics(cl) -> LinearErrorDynamics | None:
    """e' = A e with A constant, if the closed loop's error dynamics have that form; else None."""
    e, state = cl.s.e, cl.s.state
    if not e:
        return None
    sols = sp.solve([ei - Ei for ei, Ei in zip(e, cl.error_map)], list(state), dict=True)
    if len(sols) != 1:
        return None
    inv = sols[0]
    rows = []
    for Ei in cl.error_map:
        rate = sp.expand(cl.lie_derivative(Ei).xreplace(inv))
        if rate.free_symbols & set(state) - set(e):
            return None
        rows.append(rate)
    try:
        linear = all(sp.Poly(r, *e).is_linear and sp.Poly(r, *e).coeff_monomial(1) == 0 for r in rows if r != 0)
    except sp.PolynomialError:  # a rate not polynomial in e (tanh(x1)): not of the form e' = A e either
        return None
    if not linear:
        return None
    A = sp.Matrix(rows).jacobian(sp.Matrix(e))
    if A.free_symbols:
        return None  # parameter-dependent A: Hurwitz-ness would need conditions
    P = lyapunov_equation(A, sp.eye(len(e)))
    hurwitz = all(P[:k, :k].det() > 0 for k in range(1, len(e) + 1))
    return LinearErrorDynamics(A, inv, hurwitz)


@dataclass
class StateLimit:
    state: sp.Symbol
    rate_in_e: sp.Expr
    limit: sp.Expr  # in the initial state (symbols of the state stand for their values at t = 0)
    P: sp.Matrix | None


def state_limits(cl, led: LinearErrorDynamics) -> list[StateLimit]:
    """Limits of the plant states not fixed by e = 0, as expressions in the initial state."""
    e = sp.Matrix(cl.s.e)
    e0 = sp.Matrix(cl.error_map)  # e(0) in terms of the initial state
    out = []
    for xi in cl.s.x:
        expr_e = sp.expand(xi.xreplace(led.inverse))
        if not (expr_e.free_symbols & (set(cl.s.state) - set(cl.s.e))):
            continue  # x_i is a function of e alone: it tends to 0 with e
        rate = sp.expand(cl.lie_derivative(xi).xreplace(led.inverse))
        if rate.free_symbols & (set(cl.s.state) - set(cl.s.e)):
            continue
        poly = sp.Poly(rate, *cl.s.e)
        if poly.total_degree() > 2 or poly.coeff_monomial(1) != 0:
            continue
        quad = sum((c * sp.prod([v**k for v, k in zip(cl.s.e, m)]) for m, c in poly.terms() if sum(m) == 2),
                   sp.Integer(0))
        lin = sp.expand(rate - quad)
        Q = sp.hessian(quad, cl.s.e) / 2 if quad != 0 else sp.zeros(len(e), len(e))
        P = lyapunov_equation(led.A, Q) if quad != 0 else None
        c = sp.Matrix([lin]).jacobian(e) if lin != 0 else sp.zeros(1, len(e))
        limit = xi
        if P is not None:
            limit += (e0.T * P * e0)[0, 0]
        if lin != 0:
            limit -= (c * led.A.inv() * e0)[0, 0]
        out.append(StateLimit(xi, rate, sp.expand(limit), P))
    return out

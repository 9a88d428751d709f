"""Boundedness of every closed-loop state from V, and convergence of the states V does not see.

If V is positive definite and radially unbounded in the error coordinates e, and
V-dot = -sum c_i s_i^2 (c_i > 0) is an identity of the closed loop, then e stays
bounded (V(t) <= V(0)) and each s_i is square-integrable: sum c_i int s_i^2 <= V(0).
A state w that e does not determine is then bounded, and converges to a finite
limit, when its rate is a polynomial in e each of whose terms carries two factors
from the s_i: by Cauchy-Schwarz, int |s_i s_j| <= ||s_i||_2 ||s_j||_2, so w' is
integrable. Every step is exact algebra; the argument is the classical one.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import sympy as sp

from .definite import classify
from .lyapunov import identity

__all__ = ["Boundedness", "l2_boundedness"]


@dataclass
class Boundedness:
    holds: bool | None  # True: every state bounded; None: not shown
    l2: tuple  # the square-integrable error coordinates
    free: tuple  # states not determined by e
    rates: dict  # free state -> its rate in the error coordinates
    conditions: list
    reason: str


def _inverse_with_free(cl):
    """Solve e = E(s) for all states but a set of free ones, plant states tried first as free."""
    state, e = list(cl.s.state), cl.s.e
    k = len(state) - len(e)
    if k < 0:
        return None, ()
    order = list(cl.s.x) + list(cl.s.xi)
    E = sp.Matrix(cl.error_map)
    for free in combinations(order, k):
        unknowns = [v for v in state if v not in free]
        if sp.expand(E.jacobian(unknowns).det()) == 0:
            continue  # e does not determine these unknowns
        sols = sp.solve([ei - Ei for ei, Ei in zip(e, cl.error_map)], unknowns, dict=True)
        if len(sols) == 1 and set(sols[0]) == set(unknowns):
            return sols[0], free
    return None, ()


def _two_l2_factors(term, l2) -> bool:
    powers = term.as_powers_dict()
    return sum(int(powers.get(s, 0)) for s in l2) >= 2


def l2_boundedness(cl) -> Boundedness:
    e = cl.s.e
    pos = classify(cl.V_e, e, +1)
    if not (pos.definite and pos.radially_unbounded):
        return Boundedness(None, (), (), {}, [], "V is not shown positive definite and radially unbounded in e")
    ident = identity(cl)
    if not ident.holds:
        return Boundedness(None, (), (), {}, [], "the claimed V-dot is not an identity")
    neg = classify(cl.vdot_claimed_e, e, -1)
    poly = sp.Poly(sp.expand(cl.vdot_claimed_e), *e)
    if neg.sign != -1 or any(sum(m) != 2 for m, _ in poly.terms()):
        return Boundedness(None, (), (), {}, [], "V-dot is not -(a positive sum of squares of error coordinates)")
    l2 = neg.present
    inv, free = _inverse_with_free(cl)
    if inv is None:
        return Boundedness(None, l2, (), {}, [], "the states could not be written in e and a set of free states")
    known = set(e) | set(free)
    if any(sp.fraction(sp.together(v))[1].free_symbols & known for v in inv.values()):
        return Boundedness(None, l2, free, {}, [], "a state depends on e or the free states through a division")
    rates, bad = {}, []
    for w in free:
        rate = sp.expand(cl.lie_derivative(w).xreplace(inv))
        rates[w] = rate
        if rate.free_symbols & set(free) or not all(_two_l2_factors(t, l2) for t in sp.Add.make_args(rate)):
            bad.append(w)
    conds = pos.conditions + neg.conditions + [f"{c} != 0" for c in ident.conditions]
    if bad:
        return Boundedness(None, l2, free, rates, conds,
                           f"the rate of {', '.join(map(str, bad))} is not a sum of products of two L2 signals")
    return Boundedness(True, l2, free, rates, conds, "")

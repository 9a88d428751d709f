"""Closed-loop equilibria and the largest invariant set inside {V-dot = 0} (LaSalle)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp
from sympy.functions.elementary.trigonometric import TrigonometricFunction

__all__ = ["TRIG_UNSOLVED", "branch_text", "equilibria", "invariant_subset", "nonzero_x", "solve_set"]


def _subsumed(a: dict, b: dict) -> bool:
    """Is branch ``a`` contained in branch ``b`` (every equation of b holds on a)?"""
    return all(sp.cancel((k - v).xreplace(a).xreplace(a)) == 0 for k, v in b.items())


def _generic(expr):
    """``expr`` with its real parameters assumed nonzero (the generic body), to decide reality."""
    sub = {s: sp.Symbol(s.name, real=True, nonzero=True) for s in expr.free_symbols
           if s.is_real and not s.is_positive and s.is_nonzero is None}
    return expr.xreplace(sub)


def solve_set(equations, unknowns) -> list[dict]:
    """Real solution branches of polynomial ``equations``, without duplicates or sub-branches.

    Each branch maps some unknowns to expressions in the others (which are free).
    A branch is dropped when its values are not real for nonzero real parameters
    (e.g. sqrt(-1/J12**2)); a branch real only at a degenerate parameter value is
    not reported.
    """
    eqs = [sp.expand(q) for q in equations if sp.expand(q) != 0]
    if not eqs:
        return [{}]
    sols = sp.solve(eqs, list(unknowns), dict=True)
    sols = [s for s in sols if all(_generic(v).is_real is not False for v in s.values())]
    kept: list[dict] = []
    for s in sorted(sols, key=len):
        if not any(_subsumed(s, k) for k in kept):
            kept.append(s)
    return kept


#: Why the equilibria of a field with sin or cos in it are not solved.
TRIG_UNSOLVED = ("not solved: the closed-loop field has sin or cos of the state, where SymPy's solve is neither "
                 "complete (sin(2 x) - 2 sin(x) = 0 holds at every k pi; it returns x = 0 alone) nor quick (minutes)")


@cache
def equilibria(cl) -> list[dict] | None:
    """Branches of {F(x, xi) = 0}: the equilibria of the closed loop; None (`TRIG_UNSOLVED`) where the field has
    a trigonometric function of the state."""
    state = set(cl.s.state)
    if any(f.free_symbols & state for e in cl.field for f in sp.sympify(e).atoms(TrigonometricFunction)):
        return None
    return solve_set(list(cl.field), cl.s.state)


def nonzero_x(branch: dict, x) -> bool:
    """Does the branch contain points with x != 0 (some x component is free or nonzero)?"""
    return any(xi not in branch or branch[xi] != 0 for xi in x)


def branch_text(branch: dict, state) -> str:
    """A branch as readable equations, free variables named."""
    if not branch:
        return "every state"
    parts = [f"{k} = {sp.sstr(v)}" for k, v in sorted(branch.items(), key=lambda kv: state.index(kv[0]))]
    free = [str(v) for v in state if v not in branch]
    return "{" + ", ".join(parts) + "}" + (f" with {', '.join(free)} free" if free else "")


@dataclass
class Invariance:
    branches: list
    iterations: int


def invariant_subset(cl, equations, max_iter: int = 6) -> Invariance:
    """The largest invariant set of the closed loop inside {equations = 0}.

    Iterates: solve the equations, require the solved variables' time derivative
    (from the field) to equal the derivative of their solution along the free
    variables, add the mismatches as equations, and repeat until nothing new.
    """
    return _invariant_subset(cl, tuple(equations), max_iter)


@cache
def _invariant_subset(cl, equations, max_iter) -> Invariance:
    state = cl.s.state
    field = dict(zip(state, cl.field))
    pending = [list(equations)]
    done = []
    it = 0
    while pending and it < max_iter:
        it += 1
        nxt = []
        for eqs in pending:
            for br in solve_set(eqs, state):
                def sub(e, br=br):
                    return sp.expand(e.xreplace(br).xreplace(br))

                new = []
                for k, phi in br.items():
                    lhs = sub(field[k])
                    rhs = sum((sp.diff(phi, w) * sub(field[w]) for w in state if w not in br), sp.Integer(0))
                    r = sp.cancel(lhs - rhs)
                    if r != 0:
                        new.append(r)
                if new:
                    nxt.append(eqs + new)
                else:
                    done.append(br)
        pending = nxt
    if pending:
        raise RuntimeError("invariance iteration did not settle")
    kept = []
    for b in sorted(done, key=len):
        if not any(_subsumed(b, k) for k in kept):
            kept.append(b)
    return Invariance(kept, it)

"""Observability and identifiability by Lie derivatives: the rank of the observation codistribution.

For z' = F0(z) + sum_k Fk(z) u_k with outputs h(z) (Hermann and Krener), the observation space
is spanned by h and its repeated Lie derivatives L_{F_i1} ... L_{F_ij} h along the drift and
every input field; the system is locally weakly observable at z when their gradients span
R^n there. A parameter estimator's plant has its parameters among the states (z' = 0 for them),
so full rank is local identifiability of the parameters with the state.

`observation_rank` decides it exactly: it chooses n gradients independent at a random rational
point (exact arithmetic), and their determinant, a rational function, is the certificate: the
rank is n wherever it is nonzero (its factors, each != 0, are the conditions). Each condition
is then set to 0 and the search repeated one level deeper on that set, to say where the rank
really drops. When the gradients never reach rank n, a vector field V in their kernel with
L_V h = 0 and [F_i, V] parallel to V for every field proves that every Lie derivative of every
depth is annihilated by V: the rank is below n everywhere, and the combination along V is not
identifiable.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["ObservationRank", "observation_rank", "lie_derivatives"]


@dataclass
class ObservationRank:
    """Outcome of `observation_rank`."""

    holds: bool | None  # True: rank n wherever `condition` holds; False: below n everywhere; None: undecided
    n: int
    rank: int  # at the random point
    labels: list = field(default_factory=list)  # the chosen Lie derivatives
    determinant: sp.Expr | None = None
    condition: list = field(default_factory=list)  # factors that must be != 0
    degenerate: dict = field(default_factory=dict)  # factor -> (rank at a random point of its zero set, note)
    kernel: list = field(default_factory=list)  # the unidentifiable directions (holds False)
    note: str = ""


def lie_derivatives(fields: dict, outputs: dict, z, depth: int) -> list:
    """(label, function) of every L_{F_i1} ... L_{F_ij} h_m with j < depth, shallowest first."""
    Z = sp.Matrix(z)
    level = [(name, sp.expand(h)) for name, h in outputs.items()]
    found = list(level)
    for _ in range(depth - 1):
        nxt = []
        for label, phi in level:
            grad = sp.Matrix([phi]).jacobian(Z)
            for fname, F in fields.items():
                d = sp.expand((grad * F)[0])
                if d != 0:
                    nxt.append((f"L_{fname} {label}", d))
        found += nxt
        level = nxt
    return found


def _rank_at(rows, point) -> tuple[list, int]:
    """Greedily the indices of rows independent at ``point`` (exact arithmetic), and the rank."""
    chosen, mat = [], None
    for i, row in enumerate(rows):
        val = row.xreplace(point)
        trial = val if mat is None else mat.col_join(val)
        if trial.rank() > (0 if mat is None else mat.rows):
            chosen.append(i)
            mat = trial
    return chosen, (0 if mat is None else mat.rows)


def _point(symbols, seed: int, fixed=None) -> dict:
    rng = random.Random(seed)
    pt = {s: sp.Rational(rng.randint(2, 97), rng.randint(2, 37)) * (1 if s.is_positive else rng.choice((1, -1)))
          for s in symbols}
    pt.update(fixed or {})
    return pt


def _nontrivial(factors) -> list:
    """Factors that can vanish: a positive symbol (or a power of one) or a number never does."""
    keep = []
    for f in factors:
        base = f.base if f.is_Pow else f
        if base.is_number or (base.is_Symbol and base.is_positive):
            continue
        if base not in keep:
            keep.append(base)
    return keep


def _bracket(F, V, Z):
    return (V.jacobian(Z) * F - F.jacobian(Z) * V).applyfunc(sp.cancel)


def _symmetry(fields, outputs, z, rows) -> list | None:
    """Kernel vectors V of ``rows`` (symbolic) with L_V h = 0 and [F, V] in span(V) for every field, or None."""
    Z = sp.Matrix(z)
    kernel = sp.Matrix.vstack(*rows).nullspace(simplify=True)
    if not kernel:
        return None
    K = sp.Matrix.hstack(*kernel)
    m = K.cols
    for V in kernel:
        for h in outputs.values():
            if sp.cancel((sp.Matrix([h]).jacobian(Z) * V)[0]) != 0:
                return None
        for F in fields.values():
            W = sp.Matrix.hstack(K, _bracket(F, V, Z))
            if any(sp.cancel(W.extract(list(r), list(range(m + 1))).det()) != 0
                   for r in _combinations(W.rows, m + 1)):
                return None
    return [sp.simplify(v) for v in kernel]


def _combinations(n, k):
    from itertools import combinations

    return combinations(range(n), k)


def observation_rank(fields: dict, outputs: dict, z, params=(), depth: int = 3, seed: int = 1) -> ObservationRank:
    """Decide whether the Lie derivatives of ``outputs`` along ``fields`` (name -> column Matrix) up to
    ``depth`` span R^n at the states ``z``; ``params`` are the other free symbols (random values at the point)."""
    z = list(z)
    n = len(z)
    Z = sp.Matrix(z)
    funcs = lie_derivatives(fields, outputs, z, depth)
    rows = [sp.Matrix([phi]).jacobian(Z) for _, phi in funcs]
    symbols = sorted(set(z) | set(params), key=str)
    chosen, rank = _rank_at(rows, _point(symbols, seed))
    labels = [funcs[i][0] for i in chosen]
    if rank < n:
        kernel = _symmetry(fields, outputs, z, [rows[i] for i in chosen])
        if kernel is None:
            return ObservationRank(None, n, rank, labels, note=f"rank {rank} < {n} at a random point to depth "
                                   f"{depth}, and no symmetry of the fields was found that proves it everywhere")
        return ObservationRank(False, n, rank, labels, kernel=kernel)
    det = sp.factor(sp.Matrix.vstack(*[rows[i] for i in chosen]).det(method="berkowitz"))
    num, den = sp.fraction(sp.together(det))
    factors = _nontrivial([f for f, _ in sp.factor_list(num)[1]])
    res = ObservationRank(True, n, rank, labels, det, factors)
    for f in factors:
        sym = next((s for s in z if f.has(s)), None)
        sol = sp.solve(f, sym) if sym is not None else []
        if not sol:
            res.degenerate[f] = (None, "not solved")
            continue
        sub = {sym: sol[0]}
        on_set = [phi.xreplace(sub) for _, phi in lie_derivatives(fields, outputs, z, depth + 1)]
        grads = [sp.Matrix([phi]).jacobian(Z).xreplace(sub) for phi in on_set]
        fixed = {s: v for s, v in sub.items()}
        pt = _point([s for s in symbols if s != sym], seed + 1)
        _, r_set = _rank_at([g.xreplace(pt) for g in grads], {**pt, **fixed})
        res.degenerate[f] = (r_set, f"rank {r_set} of {n} at a random point of {f} = 0 with Lie derivatives to "
                                    f"depth {depth + 1}")
    return res

"""Which set points x_des the plant can hold, and what translating to x_des = 0 does to it."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["Holdable", "holdable_set", "translated_drift"]


@dataclass
class Holdable:
    conditions: list  # expressions in x that must vanish for x to be an equilibrium for some u
    annihilator: list  # row vectors w with w^T g_i = 0


def holdable_set(f: sp.Matrix, inputs: list, x) -> Holdable:
    """x is an equilibrium for some constant u iff w^T f(x) = 0 for every w annihilating the g_i.

    The input fields must be constant (as for the rigid body).
    """
    G = sp.Matrix.hstack(*inputs)
    if G.free_symbols & set(x):
        raise ValueError("holdable_set needs constant input fields")
    W = G.T.nullspace()
    conds = [sp.factor((w.T * f)[0, 0]) for w in W]
    return Holdable([c for c in conds if c != 0], [list(w) for w in W])


def translated_drift(f: sp.Matrix, x, x_des) -> sp.Matrix:
    """The drift in xi = x - x_des: f(xi + x_des), expanded (to compare with f(xi))."""
    sub = {xi: xi + d for xi, d in zip(x, x_des)}
    return f.xreplace(sub).applyfunc(sp.expand)

"""Checks on the plant alone: Lie brackets, LARC and Sussmann's bad brackets, cached per body."""

from __future__ import annotations

from functools import cache

import sympy as sp

from .checks.lie import bad_brackets, larc
from .plant import COUPLING_NAMES, drift, input_fields
from .symbolic import exact

__all__ = ["coupling_in_inertia", "generators", "plant_bad_brackets", "plant_larc", "plant_symbols"]


@cache
def plant_symbols(plant) -> tuple:
    """(x symbols, coupling values) of a body: free symbols, or its exact rationals."""
    from .plant import coupling

    x = tuple(sp.Symbol(n, real=True) for n in ("x1", "x2", "x3"))
    if plant.is_symbolic:
        J = tuple(sp.Symbol(n, real=True) for n in COUPLING_NAMES)
    else:
        J = coupling(*exact(plant.inertia))
    return x, J


def generators(x, J) -> dict:
    g1, g2 = input_fields()
    return {"f": sp.Matrix(drift(x, J)), "g1": sp.Matrix(g1), "g2": sp.Matrix(g2)}


@cache
def plant_larc(plant, depth: int = 3):
    x, J = plant_symbols(plant)
    return larc(generators(x, J), x, depth)


@cache
def plant_bad_brackets(plant, depth: int = 3):
    x, J = plant_symbols(plant)
    return bad_brackets(generators(x, J), x, depth)


def coupling_in_inertia(expr) -> str:
    """Restate a condition on J23, J31, J12 in the inertia, e.g. J12 != 0 as j1 != j2."""
    words = {"J23": "j2 != j3", "J31": "j3 != j1", "J12": "j1 != j2"}
    names = sorted(str(s) for s in sp.sympify(expr).free_symbols)
    if len(names) == 1 and sp.sympify(expr) == sp.Symbol(names[0], real=True) and names[0] in words:
        return words[names[0]]
    return ""


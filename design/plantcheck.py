"""Checks on the plant alone: Lie brackets, LARC and Sussmann's bad brackets, cached per plant."""

from __future__ import annotations

from functools import cache

import sympy as sp

from .checks.lie import bad_brackets, larc
from .params import Params

__all__ = ["condition_in_params", "generators", "plant_bad_brackets", "plant_larc", "plant_symbols"]


@cache
def plant_symbols(plant) -> tuple:
    """(x symbols, parameter values by name) of a plant: free symbols, or its exact rationals."""
    params, _ = plant.sympy_params()
    return plant.sympy_states(), Params(params, f"plant {plant.name!r}")


def generators(plant, x, p) -> dict:
    """{"f": drift, "g1": G_1, ...}: the vector fields whose brackets LARC examines."""
    out = {"f": sp.Matrix([sp.sympify(v) for v in plant.drift(x, p)])}
    for k, col in enumerate(plant.input_fields(x, p)):
        out[f"g{k + 1}"] = sp.Matrix([sp.sympify(v) for v in col])
    return out


@cache
def plant_larc(plant, depth: int = 3, deepest: int = 4):
    """`larc` of the plant's fields at ``depth``, one bracket deeper at a time up to ``deepest`` while a minor
    free of x (or a spanning set whose determinant is nonzero by its form) is not found (the attitude's third
    axis needs [f, [g1, [g2, f]]], depth 4); then at ``depth`` with the minors' common zeros solved for."""
    x, p = plant_symbols(plant)
    gens = generators(plant, x, p)
    for d in range(depth, deepest + 1):  # without solving for the minors' common zeros first: slow, and depth-bound
        res = larc(gens, x, d, solve=False)
        if res.decided:
            return res
    return larc(gens, x, depth)


@cache
def plant_bad_brackets(plant, depth: int = 3):
    x, p = plant_symbols(plant)
    return bad_brackets(generators(plant, x, p), x, depth)


def condition_in_params(plant, expr) -> str:
    """Restate a condition on a derived quantity in the parameters: for the rigid body
    J12 != 0 is j1 != j2. Empty when ``expr`` is not a single derived quantity."""
    expr = sp.sympify(expr)
    _, defs = plant.sympy_params()
    if expr not in defs:
        return ""
    num = sp.factor(sp.fraction(sp.together(defs[expr]))[0])
    terms = sp.Add.make_args(sp.expand(num))
    if len(terms) == 2 and {sp.sign(t.as_coeff_Mul()[0]) for t in terms} == {1, -1}:
        pos = next(t for t in terms if t.as_coeff_Mul()[0] > 0)
        neg = next(t for t in terms if t.as_coeff_Mul()[0] < 0)
        return f"{sp.sstr(pos)} != {sp.sstr(-neg)}"
    return f"{sp.sstr(num)} != 0"

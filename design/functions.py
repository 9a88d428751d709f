"""The functions a law, V and V-dot may use beyond + - * / and integer powers: one table, three backends.

Each entry maps a name to its SymPy, CasADi and float form; the public functions
dispatch on the argument's type (as opengen's ``fmax`` picks numpy or CasADi),
so a law written once with them builds SymPy expressions for proofs, CasADi SX
for code generation and floats for spot checks. Any other number type that has
a method of the function's name (``v.tanh()``, as numpy's ufuncs ask an object)
answers for itself: the harness's error-scale type does::

    from design.functions import sat, tanh

    def control(x, xi, p):
        return (-p["c"] * tanh(x[0]), -p["c"] * sat(x[1]))

Real powers ``q**0.5`` and ``q**r`` need no entry: the three backends share
``**``. They are proved only where ``q > 0`` (the identity check says so). A
string V or V-dot may name every function of the table.

| name | meaning | how the identity check treats it |
| --- | --- | --- |
| ``sqrt(q)`` | q**(1/2), q > 0 | an algebraic symbol r with r**2 = q |
| ``tanh``, ``atan``, ``exp`` | as usual | transcendental symbols; their derivatives are in the same symbols |
| ``sin``, ``cos`` | of an angle, in rad | symbols s, c of each angle, s**2 + c**2 = 1 (multiple angles expanded) |
| ``atan2(y, x)`` | the angle of (x, y), in (-pi, pi] | a symbol; its derivative (x y' - y x')/(x**2 + y**2) |
| ``sat(v)`` | smooth saturation v / sqrt(1 + v**2), in (-1, 1) | algebraic (a sqrt) |
| ``abs_(v)`` | \\|v\\| | v sign(v) |
| ``sign(v)`` | -1, 0, 1 | a symbol s with s**2 = 1, valid where v != 0; a V whose V-dot needs d sign/dv is refused |
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

__all__ = ["FUNCTIONS", "Function", "abs_", "atan", "atan2", "cos", "exp", "sat", "sign", "sin", "sqrt", "tanh",
           "sympy_names", "clip", "atanh", "fmax"]


def _casadi():
    import casadi  # imported on first CasADi use: the proofs need no CasADi

    return casadi


def _float_sign(v):
    return math.copysign(1.0, v) if v != 0 else 0.0


@dataclass(frozen=True)
class Function:
    """One allowed function: its SymPy, CasADi and float forms, and what it means."""

    name: str
    sympy: Callable
    casadi: Callable
    float: Callable
    doc: str


#: name -> `Function`. Adding a function is one entry (and its treatment in `design.checks.transcendental`).
FUNCTIONS = {
    "sqrt": Function("sqrt", sp.sqrt, lambda v: _casadi().sqrt(v), math.sqrt, "square root of a positive quantity"),
    "tanh": Function("tanh", sp.tanh, lambda v: _casadi().tanh(v), math.tanh, "hyperbolic tangent"),
    "atan": Function("atan", sp.atan, lambda v: _casadi().atan(v), math.atan, "arc tangent"),
    "exp": Function("exp", sp.exp, lambda v: _casadi().exp(v), math.exp, "exponential"),
    "sin": Function("sin", sp.sin, lambda v: _casadi().sin(v), math.sin, "sine of an angle [rad]"),
    "cos": Function("cos", sp.cos, lambda v: _casadi().cos(v), math.cos, "cosine of an angle [rad]"),
    "sat": Function("sat", lambda v: v / sp.sqrt(1 + v**2), lambda v: v / _casadi().sqrt(1 + v**2),
                    lambda v: v / math.sqrt(1.0 + v * v), "smooth saturation v / sqrt(1 + v^2)"),
    "abs_": Function("abs_", sp.Abs, lambda v: _casadi().fabs(v), abs, "absolute value"),
    "sign": Function("sign", sp.sign, lambda v: _casadi().sign(v), _float_sign, "sign: -1, 0 or 1"),
}


def _backend(v) -> str:
    if isinstance(v, sp.Basic):
        return "sympy"
    module = type(v).__module__ or ""
    if module.startswith("casadi"):
        return "casadi"
    return "float"


def _dispatch(name: str):
    entry = FUNCTIONS[name]

    def call(v):
        kind = _backend(v)
        if kind == "float":
            own = getattr(type(v), name, None)
            if own is not None:  # a number type of its own answers for itself, as numpy's ufuncs call
                return own(v)    # an object's method of the same name (harness.scale.Scaled)
            return entry.float(float(v))
        return getattr(entry, kind)(v)

    call.__name__ = name
    call.__doc__ = f"{entry.doc}, on SymPy, CasADi or float arguments (see `FUNCTIONS`)."
    return call


sqrt = _dispatch("sqrt")
tanh = _dispatch("tanh")
atan = _dispatch("atan")
exp = _dispatch("exp")
sin = _dispatch("sin")
cos = _dispatch("cos")
sat = _dispatch("sat")
abs_ = _dispatch("abs_")
sign = _dispatch("sign")


def clip(v, bound):
    """v clamped to [-bound, bound] exactly (min and max round nothing), on SymPy, CasADi or floats.

    Not one of `FUNCTIONS` (it takes two arguments, and a law's V-dot proof has no use for
    it): the NMPC's output map, where |clip(v, b)| <= b holds by construction for b > 0.
    """
    kind = _backend(v) if _backend(v) != "float" else _backend(bound)
    if kind == "sympy":
        return sp.Min(sp.Max(v, -bound), bound)
    if kind == "casadi":
        ca = _casadi()
        return ca.fmin(ca.fmax(v, -bound), bound)
    return min(max(float(v), -float(bound)), float(bound))


def fmax(a, b, evaluate: bool = True):
    """The larger of a and b, exactly, on SymPy, CasADi or floats (like `clip`, not one of `FUNCTIONS`).

    ``evaluate=False`` keeps SymPy's Max as written (its arguments in SymPy's canonical order): on large
    arguments its evaluation, a search for pairs it can order, costs seconds and, where the caller needs
    only Max's sign from its arguments', decides nothing."""
    kinds = {_backend(a), _backend(b)}
    if "sympy" in kinds:
        return sp.Max(a, b, evaluate=evaluate)
    if "casadi" in kinds:
        return _casadi().fmax(a, b)
    return max(float(a), float(b))


def atan2(y, x):
    """The angle of the point (x, y) in (-pi, pi], on SymPy, CasADi or floats (a number type with an ``atan2``
    method, as `harness.scale.Scaled`, answers for itself). Two arguments, so not in `FUNCTIONS`; a string V
    or V-dot may name it. The identity check treats it as a symbol whose derivative is rational."""
    kinds = {_backend(y), _backend(x)}
    if "sympy" in kinds:
        return sp.atan2(y, x)
    if "casadi" in kinds:
        return _casadi().atan2(y, x)
    for cls in (type(y), type(x)):
        if getattr(cls, "atan2", None) is not None:  # y.atan2(x), y lifted to that type
            return (y if isinstance(y, cls) else cls(y)).atan2(x)
    return math.atan2(float(y), float(x))


def atanh(v):
    """The inverse hyperbolic tangent of v in (-1, 1), on SymPy, CasADi or floats.

    Not one of `FUNCTIONS` (no law's V-dot uses it): the estimator's projection onto the
    couplings' physical set (`design.library.ekf_rigid_body`), where tanh(a1) + ... is solved in a.
    """
    kind = _backend(v)
    if kind == "sympy":
        return sp.atanh(v)
    if kind == "casadi":
        return _casadi().atanh(v)
    return math.atanh(float(v))


def sympy_names() -> dict:
    """The names a V or V-dot string may use, as SymPy callables (``abs`` too, for ``abs_``)."""
    names = {n: f.sympy for n, f in FUNCTIONS.items()}
    names["abs"] = sp.Abs
    names["atan2"] = sp.atan2
    return names

"""SymPy form of a design: its symbols, closed-loop vector field and Lyapunov functions.

Proofs run on these expressions. With a free plant the couplings J23, J31, J12
are independent real symbols, so a verdict holds for every body; with a numeric
plant they are the exact rationals of its inertia.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property

import sympy as sp

from .plant import COUPLING_NAMES, INERTIA_NAMES, coupling, dynamics

__all__ = ["ClosedLoop", "Symbols", "closed_loop", "symbols_for", "exact"]


@dataclass(frozen=True)
class Symbols:
    """The SymPy symbols of one design."""

    x: tuple
    xi: tuple
    e: tuple
    params: dict  # every parameter: inertia, couplings, gains (symbol or exact number)
    law_params: dict  # the subset the control and update laws may read

    @property
    def state(self) -> tuple:
        return self.x + self.xi

    @property
    def param_symbols(self) -> set:
        return {v for v in self.params.values() if isinstance(v, sp.Symbol)}

    @property
    def allowed(self) -> set:
        return set(self.state) | self.param_symbols

    @property
    def allowed_e(self) -> set:
        return set(self.e) | self.param_symbols


def exact(values) -> list:
    """Floats as the exact rationals of their shortest decimal form (900.0 -> 900, 0.1 -> 1/10)."""
    return [sp.Rational(repr(float(v))) for v in values]


@cache
def symbols_for(design) -> Symbols:
    """Symbols of ``design``: x1..x3, its xi and error names, and its parameters."""
    real = dict(real=True)
    x = tuple(sp.Symbol(n, **real) for n in ("x1", "x2", "x3"))
    xi = tuple(sp.Symbol(n, **real) for n in design.xi_names)
    # Dummies: an error coordinate may share its name with a state (x1, theta_tilde).
    e = tuple(sp.Dummy(n, **real) for n in design.error_names)
    params = {}
    if design.plant.is_symbolic:
        params.update({n: sp.Symbol(n, positive=True) for n in INERTIA_NAMES})
        params.update({n: sp.Symbol(n, **real) for n in COUPLING_NAMES})
    else:
        js = exact(design.plant.inertia)
        params.update(dict(zip(INERTIA_NAMES, js)))
        params.update(dict(zip(COUPLING_NAMES, coupling(*js))))
    for g in design.gains:
        params[g.name] = sp.Symbol(g.name, positive=True) if g.positive else sp.Symbol(g.name, **real)
    law = {n: params[n] for n in design.law_params}
    law.update({g.name: params[g.name] for g in design.gains})
    return Symbols(x, xi, e, params, law)


class ClosedLoop:
    """The closed loop of a design in SymPy: plant and controller states together."""

    def __init__(self, design):
        from .spec import Params

        self.design = design
        self.s = symbols_for(design)
        self.p = Params(self.s.params, f"design {design.name!r}")
        self.law_p = Params(self.s.law_params, f"design {design.name!r}: control/update law")

    @property
    def couplings(self) -> tuple:
        return tuple(self.s.params[n] for n in COUPLING_NAMES)

    @cached_property
    def u(self) -> tuple:
        return tuple(sp.sympify(v) for v in self.design.control(self.s.x, self.s.xi, self.law_p))

    @cached_property
    def xi_dot(self) -> tuple:
        return tuple(sp.sympify(v) for v in self.design.update(self.s.x, self.s.xi, self.law_p))

    @cached_property
    def field(self) -> sp.Matrix:
        """F(x, xi): the closed-loop vector field over the state (x, xi)."""
        xdot = dynamics(self.s.x, self.u, self.couplings)
        return sp.Matrix(list(xdot) + list(self.xi_dot))

    @cached_property
    def error_map(self) -> tuple:
        """The error coordinates as expressions in the state."""
        return tuple(sp.sympify(v) for v in self.design.errors(self.s.x, self.s.xi, self.p))

    @cached_property
    def error_subs(self) -> dict:
        return dict(zip(self.s.e, self.error_map))

    @cached_property
    def V_e(self) -> sp.Expr:
        return sp.sympify(self.design.V(self.s.e, self.p))

    @cached_property
    def vdot_claimed_e(self) -> sp.Expr:
        return sp.sympify(self.design.vdot(self.s.e, self.p))

    @cached_property
    def V(self) -> sp.Expr:
        """V in the state coordinates."""
        return self.V_e.xreplace(self.error_subs)

    def lie_derivative(self, h) -> sp.Expr:
        """dh/dt along the closed loop."""
        return sum((sp.diff(h, v) * fv for v, fv in zip(self.s.state, self.field)), sp.Integer(0))

    @cached_property
    def vdot(self) -> sp.Expr:
        """V-dot computed exactly from the closed loop."""
        return self.lie_derivative(self.V)


@cache
def closed_loop(design) -> ClosedLoop:
    """Cached `ClosedLoop` of ``design``."""
    return ClosedLoop(design)

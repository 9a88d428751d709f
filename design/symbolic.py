"""SymPy form of a design: its symbols, closed-loop vector field and Lyapunov functions.

Proofs run on these expressions. With a free plant the parameters are symbols
and its derived quantities (the rigid body's J23, J31, J12) independent real
symbols, so a verdict holds for every body; with a numeric plant they are the
exact rationals of its values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property

import sympy as sp

from .params import Params
from .plant import exact

__all__ = ["ClosedLoop", "Symbols", "closed_loop", "symbols_for", "exact"]


@dataclass(frozen=True)
class Symbols:
    """The SymPy symbols of one design."""

    x: tuple
    xi: tuple
    e: tuple
    params: dict  # every parameter: the plant's, its derived quantities, gains (symbol or exact number)
    law_params: dict  # the subset the control and update laws may read
    definitions: dict = field(default_factory=dict)  # free plant: derived symbol -> its definition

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


@cache
def symbols_for(design) -> Symbols:
    """Symbols of ``design``: the plant's states, its xi and error names, and its parameters."""
    real = dict(real=True)
    x = design.plant.sympy_states()
    xi = tuple(sp.Symbol(n, **real) for n in design.xi_names)
    # Dummies: an error coordinate may share its name with a state (x1, theta_tilde).
    e = tuple(sp.Dummy(n, **real) for n in design.error_names)
    params, definitions = design.plant.sympy_params()
    for g in design.gains:
        params[g.name] = sp.Symbol(g.name, positive=True) if g.positive else sp.Symbol(g.name, **real)
    law = {n: params[n] for n in design.law_params}
    law.update({g.name: params[g.name] for g in design.gains})
    return Symbols(x, xi, e, params, law, definitions)


class ClosedLoop:
    """The closed loop of a design in SymPy: plant and controller states together."""

    def __init__(self, design):
        self.design = design
        self.s = symbols_for(design)
        self.p = Params(self.s.params, f"design {design.name!r}")
        self.law_p = Params(self.s.law_params, f"design {design.name!r}: control/update law")

    @cached_property
    def u(self) -> tuple:
        return tuple(sp.sympify(v) for v in self.design.control(self.s.x, self.s.xi, self.law_p))

    @cached_property
    def xi_dot(self) -> tuple:
        return tuple(sp.sympify(v) for v in self.design.update(self.s.x, self.s.xi, self.law_p))

    @cached_property
    def field(self) -> sp.Matrix:
        """F(x, xi): the closed-loop vector field over the state (x, xi)."""
        xdot = self.design.plant.dynamics(self.s.x, self.u, self.p)
        return sp.Matrix([sp.sympify(v) for v in xdot] + list(self.xi_dot))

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

"""A design lowered to run-time-parametrised functions: control, update and one sample step.

The parameter vector p is the plant's parameters (the rigid body's inertia j1, j2,
j3 in kg m^2) followed by the design's gains, so one generated file serves any
body. The derived quantities a law reads (the rigid body's J23, J31, J12) are
computed from p inside the function; an adaptive law reads none of them. The
physical inputs are the plant's input map of the commands (tau_i = j_i u_i).

Every function here is plain arithmetic over whatever numbers are passed in;
`lower` builds the CasADi Functions from them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca

from design.discretize import METHODS
from design.errors import DesignError
from design.spec import Params

__all__ = ["param_names", "law_params", "control_tau", "update", "step", "Lowered", "lower", "c_prefix"]


def param_names(design) -> tuple:
    """Order of the run-time parameter vector: the plant's parameters, then the gains."""
    return design.vector_names


def _plant_part(design, p) -> dict:
    return dict(zip(design.plant.param_names, p[:len(design.plant.params)]))


def law_params(design, p) -> Params:
    """The parameters the design's laws may read, computed from the vector ``p``."""
    pl = design.plant
    base = _plant_part(design, p)
    every = pl.evaluate(base) if any(n in pl.derived_names for n in design.law_params) else base
    values = {n: every[n] for n in design.law_params}
    values.update(zip(design.gain_names, p[len(pl.params):]))
    return Params(values, f"design {design.name!r}: control/update law")


def control_tau(design, x, xi, p):
    """(u, tau): the normalised commands and the physical inputs (for the rigid body, torque in N m)."""
    u = tuple(design.control(x, xi, law_params(design, p)))
    return u, tuple(design.plant.physical(u, _plant_part(design, p)))


def update(design, x, xi, p):
    return tuple(design.update(x, xi, law_params(design, p)))


def step(design, x, xi, p, dt, method="rk4"):
    """(tau, xi_next): physical inputs at this sample, xi advanced over dt with x held (zero-order hold)."""
    _, tau = control_tau(design, x, xi, p)
    if not design.xi_names:
        return tau, ()
    xi_next = METHODS[method](lambda z: update(design, x, z, p), tuple(xi), dt)
    return tau, tuple(xi_next)


def c_prefix(design) -> str:
    """The C prefix of a design's symbols: ``rbs_`` and its name with '-' as '_'."""
    ident = "rbs_" + design.name.replace("-", "_")
    if not re.fullmatch(r"[a-z][a-z0-9_]*", ident):
        raise DesignError(f"design name {design.name!r} does not make a C identifier "
                          "(use lower-case letters, digits, '-' and '_')")
    return ident


@dataclass(frozen=True)
class Lowered:
    """The CasADi Functions of one design, and what the C API needs to know about them."""

    design: object
    method: str
    prefix: str
    control: ca.Function  # (x, xi, p) -> (u, tau)
    update: ca.Function  # (x, xi, p) -> xi_dot
    step: ca.Function  # (x, xi, p, dt) -> (tau, xi_next)

    @property
    def functions(self) -> tuple:
        return (self.control, self.update, self.step)

    @property
    def nxi(self) -> int:
        return len(self.design.xi_names)

    @property
    def np(self) -> int:
        return len(param_names(self.design))


def _vec(items):
    return ca.vertcat(*items) if items else ca.SX(0, 1)


#: CasADi eliminates common subexpressions in the SX graph (e.g. the x-only terms that RK4
#: re-evaluates at every stage, since x is held over the sample).
FUNCTION_OPTIONS = {"cse": True}


def lower(design, method: str = "rk4") -> Lowered:
    """Build the CasADi Functions of ``design``, named ``<prefix>_casadi_{control,update,step}``."""
    if method not in METHODS:
        raise DesignError(f"unknown integration method {method!r} (choose from {', '.join(METHODS)})")
    prefix = c_prefix(design)
    nx, nxi, names = design.plant.nx, len(design.xi_names), param_names(design)
    X, XI, P, DT = ca.SX.sym("x", nx), ca.SX.sym("xi", nxi), ca.SX.sym("p", len(names)), ca.SX.sym("dt")
    x = [X[i] for i in range(nx)]
    xi = [XI[i] for i in range(nxi)]
    p = [P[i] for i in range(len(names))]
    u, tau = control_tau(design, x, xi, p)
    f_control = ca.Function(f"{prefix}_casadi_control", [X, XI, P], [_vec(u), _vec(tau)],
                            ["x", "xi", "p"], ["u", "tau"], FUNCTION_OPTIONS)
    f_update = ca.Function(f"{prefix}_casadi_update", [X, XI, P], [_vec(update(design, x, xi, p))],
                           ["x", "xi", "p"], ["xi_dot"], FUNCTION_OPTIONS)
    tau_s, xi_next = step(design, x, xi, p, DT, method)
    f_step = ca.Function(f"{prefix}_casadi_step", [X, XI, P, DT], [_vec(tau_s), _vec(xi_next)],
                         ["x", "xi", "p", "dt"], ["tau", "xi_next"], FUNCTION_OPTIONS)
    return Lowered(design, method, prefix, f_control, f_update, f_step)

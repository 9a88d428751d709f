"""The sampled-data closed loop of a lowered design, as CasADi Functions.

One sample: the controller's `step` (the Function exported to C) gives the torque
and the next controller state; the plant is integrated over dt by RK4 with
sub-steps, the torque held (zero-order hold). `rbsteer simulate --mode sampled`,
the sweeps and the C harness's Python reference all use this one definition.
"""

from __future__ import annotations

import casadi as ca

from design.plant import coupling, dynamics

from .lowering import Lowered

__all__ = ["plant_rk4", "sample_function"]


def plant_rk4(substeps: int) -> ca.Function:
    """(x, tau, j, dt) -> x after dt: RK4 with ``substeps`` steps, tau held, u = tau / j."""
    x, tau, j, dt = ca.SX.sym("x", 3), ca.SX.sym("tau", 2), ca.SX.sym("j", 3), ca.SX.sym("dt")

    def f(z):
        u = (tau[0] / j[0], tau[1] / j[1])
        return ca.vertcat(*dynamics([z[0], z[1], z[2]], u, coupling(j[0], j[1], j[2])))

    h = dt / substeps
    z = x
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_rk4", [x, tau, j, dt], [z], ["x", "tau", "j", "dt"], ["x_next"])


def sample_function(low: Lowered, substeps: int = 4) -> ca.Function:
    """(x, xi, p, j, dt) -> (x_next, xi_next, tau): one controller sample and the plant over dt.

    ``p`` is the controller's parameter vector, ``j`` the true inertia of the body.
    """
    x = ca.SX.sym("x", 3)
    xi = ca.SX.sym("xi", low.nxi)
    p = ca.SX.sym("p", low.np)
    j = ca.SX.sym("j", 3)
    dt = ca.SX.sym("dt")
    tau, xi_next = low.step(x, xi, p, dt)
    x_next = plant_rk4(substeps)(x, tau, j, dt)
    return ca.Function("sample", [x, xi, p, j, dt], [x_next, xi_next, tau],
                       ["x", "xi", "p", "j", "dt"], ["x_next", "xi_next", "tau"])

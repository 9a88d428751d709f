"""The sampled-data closed loop of a lowered design, as CasADi Functions, for any plant.

One sample: the controller's `step` (the Function exported to C) gives the torque
and the next controller state; the plant is integrated over dt by RK4 with
sub-steps, the torque held (zero-order hold). `rbsteer simulate --mode sampled`,
the sweeps and the C harness's Python reference all use this one definition.
"""

from __future__ import annotations

import casadi as ca

from design.integrate import plant_rk4

from .lowering import Lowered

__all__ = ["clip", "plant_rk4", "sample_function", "delayed_sample_function"]


def clip(tau, bound):
    """Each physical input clipped to [-bound_k, bound_k], as a saturating actuator does; None: unbounded."""
    if bound is None:
        return tau
    out = [ca.fmin(ca.fmax(tau[k], -b), b) if b is not None else tau[k] for k, b in enumerate(bound)]
    return ca.vertcat(*out)


def sample_function(low: Lowered, substeps: int = 4, bound=None, noise: bool = False) -> ca.Function:
    """(x, xi, p, pp, dt) -> (x_next, xi_next, tau): one controller sample and the plant over dt.

    ``p`` is the controller's parameter vector, ``pp`` the true plant's parameters.
    ``bound`` (one value or None per physical input) clips the torque the plant receives,
    and ``tau`` is then the clipped torque. ``noise=True`` adds a sixth input ``n``, the
    measurement error: the controller sees x + n, the plant evolves from x.
    """
    plant = low.design.plant
    x = ca.SX.sym("x", plant.nx)
    xi = ca.SX.sym("xi", low.nxi)
    p = ca.SX.sym("p", low.np)
    pp = ca.SX.sym("pp", len(plant.params))
    dt = ca.SX.sym("dt")
    n = ca.SX.sym("n", plant.nx)
    tau, xi_next = low.step(x + n if noise else x, xi, p, dt)
    tau = clip(tau, bound)
    x_next = plant_rk4(plant, substeps)(x, tau, pp, dt)
    ins, names = [x, xi, p, pp, dt] + ([n] if noise else []), ["x", "xi", "p", "pp", "dt"] + (["n"] if noise else [])
    return ca.Function("sample", ins, [x_next, xi_next, tau], names, ["x_next", "xi_next", "tau"])


def delayed_sample_function(low: Lowered, substeps: int = 4, bound=None, delay: int = 0) -> ca.Function:
    """(x, xi, buf, p, pp, dt, n) -> (x_next, xi_next, buf_next, tau): one sample with the measurement
    ``delay`` whole samples old.

    ``buf`` holds the last ``delay`` true states, oldest first (``delay * nx`` values); the controller
    sees the oldest plus the noise ``n`` (with ``delay = 0``: x + n, as `sample_function` with noise).
    """
    plant = low.design.plant
    nx = plant.nx
    x, xi = ca.SX.sym("x", nx), ca.SX.sym("xi", low.nxi)
    buf = ca.SX.sym("buf", delay * nx)
    p, pp = ca.SX.sym("p", low.np), ca.SX.sym("pp", len(plant.params))
    dt, n = ca.SX.sym("dt"), ca.SX.sym("n", nx)
    seen = (buf[:nx] if delay else x) + n
    tau, xi_next = low.step(seen, xi, p, dt)
    tau = clip(tau, bound)
    x_next = plant_rk4(plant, substeps)(x, tau, pp, dt)
    buf_next = ca.vertcat(buf[nx:], x) if delay else buf
    return ca.Function("delayed_sample", [x, xi, buf, p, pp, dt, n], [x_next, xi_next, buf_next, tau],
                       ["x", "xi", "buf", "p", "pp", "dt", "n"], ["x_next", "xi_next", "buf_next", "tau"])

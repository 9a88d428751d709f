"""Mode 2: the sampled closed loop in Python, with the same CasADi step Function as the C.

Between samples the plant is integrated by RK4 with sub-steps, the torque held
(zero-order hold); the controller runs once a sample through the lowered `step`.
The harness runs the same scheme in C and compares the trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from codegen.lowering import Lowered
from design.plant import coupling, dynamics

__all__ = ["ClosedLoopSetup", "plant_rk4", "simulate", "write_closed_loop"]


@dataclass(frozen=True)
class ClosedLoopSetup:
    x0: tuple
    xi0: tuple
    params: tuple  # controller parameter vector (inertia, gains)
    inertia: tuple  # the true body
    dt: float = 1e-3
    steps: int = 20000
    substeps: int = 4
    stride: int = 100  # compare every stride-th sample
    tol: float = 1e-9  # relative to max(1, |value|)


def plant_rk4(substeps: int) -> ca.Function:
    """(x, tau, j, dt) -> x after dt: RK4 with ``substeps`` steps, tau held, u = tau / j."""
    x, tau, j, dt = ca.SX.sym("x", 3), ca.SX.sym("tau", 2), ca.SX.sym("j", 3), ca.SX.sym("dt")

    def f(z):
        return ca.vertcat(*dynamics([z[0], z[1], z[2]], (tau[0] / j[0], tau[1] / j[1]), coupling(j[0], j[1], j[2])))

    h = dt / substeps
    z = x
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_rk4", [x, tau, j, dt], [z])


def simulate(low: Lowered, setup: ClosedLoopSetup) -> np.ndarray:
    """Samples (x, xi) at every stride-th step, rows in time order, steps / stride + 1 rows."""
    x = ca.SX.sym("x", 3)
    xi = ca.SX.sym("xi", low.nxi)
    p = ca.SX.sym("p", low.np)
    j = ca.SX.sym("j", 3)
    dt = ca.SX.sym("dt")
    tau, xi_next = low.step(x, xi, p, dt)
    x_next = plant_rk4(setup.substeps)(x, tau, j, dt)
    sample = ca.Function("sample", [x, xi, p, j, dt], [x_next, xi_next])
    n_per = setup.stride
    block = sample.mapaccum("block", n_per, [0, 1], [0, 1])
    xs, xis = np.array(setup.x0, float), np.array(setup.xi0, float)
    P = np.tile(np.array(setup.params, float)[:, None], (1, n_per))
    Jt = np.tile(np.array(setup.inertia, float)[:, None], (1, n_per))
    T = np.full((1, n_per), setup.dt)
    rows = [np.concatenate([xs, xis])]
    for _ in range(setup.steps // n_per):
        X, XI = block(xs, xis, P, Jt, T)
        xs = X.full()[:, -1]
        xis = XI.full()[:, -1] if low.nxi else np.zeros(0)
        rows.append(np.concatenate([xs, xis]))
    return np.array(rows)


def write_closed_loop(path, setup: ClosedLoopSetup, samples: np.ndarray) -> None:
    def block(vals):
        return f"{len(vals)} " + " ".join(repr(float(v)) for v in vals)

    with open(path, "w", encoding="ascii") as fh:
        fh.write(block(setup.x0) + "\n" + block(setup.xi0) + "\n" + block(setup.params) + "\n")
        fh.write(block(setup.inertia) + "\n")
        fh.write(block([setup.dt, setup.steps, setup.substeps, setup.stride, setup.tol]) + "\n")
        for row in samples:
            fh.write(block(row) + "\n")

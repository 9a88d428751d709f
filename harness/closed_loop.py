"""Mode 2: the sampled closed loop in Python (codegen.sampled), written for the C to compare against.

Between samples the plant is integrated by RK4 with sub-steps, the torque held
(zero-order hold); the controller runs once a sample through the lowered `step`.
The harness runs the same scheme in C and compares the trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.lowering import Lowered
from codegen.sampled import sample_function

from .vectors import block

__all__ = ["ClosedLoopSetup", "simulate", "write_closed_loop"]


@dataclass(frozen=True)
class ClosedLoopSetup:
    x0: tuple
    xi0: tuple
    params: tuple  # controller parameter vector (plant parameters, gains)
    plant_params: tuple  # the true plant's parameters (for the rigid body, its inertia)
    dt: float = 1e-3
    steps: int = 20000
    substeps: int = 4
    stride: int = 100  # compare every stride-th sample
    tol: float = 1e-9  # relative to max(1, |value|)


def simulate(low: Lowered, setup: ClosedLoopSetup) -> np.ndarray:
    """Samples (x, xi) at every stride-th step, rows in time order, steps / stride + 1 rows."""
    block = sample_function(low, setup.substeps).mapaccum("block", setup.stride, [0, 1], [0, 1])
    n_per = setup.stride
    xs, xis = np.array(setup.x0, float), np.array(setup.xi0, float)
    P = np.tile(np.array(setup.params, float)[:, None], (1, n_per))
    Jt = np.tile(np.array(setup.plant_params, float)[:, None], (1, n_per))
    T = np.full((1, n_per), setup.dt)
    rows = [np.concatenate([xs, xis])]
    for _ in range(setup.steps // n_per):
        X, XI, _ = block(xs, xis, P, Jt, T)
        xs = X.full()[:, -1]
        xis = XI.full()[:, -1] if low.nxi else np.zeros(0)
        rows.append(np.concatenate([xs, xis]))
    return np.array(rows)


def write_closed_loop(path, setup: ClosedLoopSetup, samples: np.ndarray) -> None:
    with open(path, "w", encoding="ascii") as fh:
        fh.write(block(setup.x0) + "\n" + block(setup.xi0) + "\n" + block(setup.params) + "\n")
        fh.write(block(setup.plant_params) + "\n")
        fh.write(block([setup.dt, setup.steps, setup.substeps, setup.stride, setup.tol]) + "\n")
        for row in samples:
            fh.write(block(row) + "\n")

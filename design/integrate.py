"""The plant integrated over one sample by fixed-step RK4, the input held: the simulations' and harness's plant."""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

__all__ = ["plant_rk4"]


def plant_rk4(plant, substeps: int, name: str = "plant_rk4") -> ca.Function:
    """(x, tau, pp, dt) -> x after dt: RK4 with ``substeps`` steps, tau held, u from the plant's input map.

    ``pp`` is the plant's parameter vector (for the rigid body the true inertia). A plant is a value:
    the Function of an equal plant is built once a process (a CasADi Function is immutable, and its
    calls from Python take memory of their own), so the closed loops of a claim, a campaign or a
    benchmark do not rebuild it; a plant that cannot be hashed gets a new one each call.
    """
    try:
        return _cached(plant, substeps, name)
    except TypeError:  # a field that is not hashable (a user's list)
        return _build(plant, substeps, name)


@lru_cache(maxsize=64)
def _cached(plant, substeps: int, name: str) -> ca.Function:
    return _build(plant, substeps, name)


def _build(plant, substeps: int, name: str) -> ca.Function:
    x, tau = ca.SX.sym("x", plant.nx), ca.SX.sym("tau", plant.nu)
    pp, dt = ca.SX.sym("pp", len(plant.params)), ca.SX.sym("dt")
    base = dict(zip(plant.param_names, [pp[i] for i in range(len(plant.params))]))
    every = plant.evaluate(base)
    u = plant.normalised([tau[k] for k in range(plant.nu)], base)

    def f(z):
        return ca.vertcat(*plant.dynamics([z[i] for i in range(plant.nx)], u, every))

    h = dt / substeps
    z = x
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(name, [x, tau, pp, dt], [z], ["x", "tau", "pp", "dt"], ["x_next"])

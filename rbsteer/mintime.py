"""The minimum time to steer a plant's state to a ball around the origin under per-axis input bounds.

A free-final-time optimal control problem, built from the `Plant`'s own dynamics
and input map, solved by CasADi Opti with IPOPT:

    minimise T  subject to  x' = f(x) + G(x) u(tau),  x(0) = x0,  |tau_k| <= tau_max,
                            |x(T)| <= radius  (x(T) = 0 when radius is 0),

with tau piecewise constant on N equal intervals of length T/N and the dynamics
by multiple shooting: one RK4 step per interval (`rk4_substeps` sub-steps). The
problem is non-convex, so it is solved from several initial guesses and the best
converged solution kept. The optimal input is then re-integrated by CVODES
(abstol 1e-12, reltol 1e-10), a different integrator from the one the optimiser
saw; ``end_error`` is how far that end state lies outside the target ball.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from design.errors import RbsteerError

from . import progress

__all__ = ["MinTime", "min_time", "switching_times", "CVODES_OPTIONS", "IPOPT_OPTIONS"]

CVODES_OPTIONS = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 1_000_000}
IPOPT_OPTIONS = {"tol": 1e-10, "acceptable_tol": 1e-8, "max_iter": 3000, "print_level": 0, "sb": "yes"}


@dataclass(frozen=True)
class MinTime:
    """The result of `min_time`: the time, the optimal input and its check by CVODES."""

    t_min: float  # s
    t: np.ndarray  # the N + 1 grid times, s
    x: np.ndarray  # (N + 1, nx) states on the grid, from the optimiser
    tau: np.ndarray  # (N, nu) the physical inputs, constant on each interval
    switches: tuple  # times at which some input changes sign, s (sorted)
    end_error: float  # max(0, |x_cvodes(T)| - radius), in the state's unit
    x_end: tuple  # x(T) by CVODES
    guesses: int  # initial guesses tried
    converged: int  # of which IPOPT solved
    input_names: tuple = ()
    state_names: tuple = ()
    switches_by_input: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"t_min": self.t_min, "switches": list(self.switches), "end_error": self.end_error}


def switching_times(t, tau, names, bound) -> dict:
    """name -> times at which that input switches between -bound and +bound.

    A switch inside an interval shows as one (or a few) intervals with an intermediate
    value; the switch time is placed where a jump between the two bounds gives the
    same impulse over those intervals, so it is not quantised to the grid.
    """
    h = float(t[1] - t[0])
    out = {}
    for k, name in enumerate(names):
        v = np.asarray(tau[:, k], float)
        sat = np.where(np.abs(v) >= bound * (1 - 1e-6), np.sign(v), 0.0)
        times, last = [], None  # last: index of the last saturated interval
        for i in range(len(v)):
            if sat[i] == 0:
                continue
            if last is not None and sat[i] != sat[last]:
                a, b = sat[last] * bound, sat[i] * bound
                run = v[last + 1:i]
                times.append(float(t[last + 1] + h * np.sum((run - b) / (a - b))))
            last = i
        out[name] = times
    return out


def _rk4(f, x, u, h, n):
    for _ in range(n):
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _ode(plant, values):
    """(x, tau) -> x' as a CasADi Function, the plant's dynamics with its input map."""
    x, tau = ca.SX.sym("x", plant.nx), ca.SX.sym("tau", plant.nu)
    base = dict(zip(plant.param_names, values))
    u = plant.normalised([tau[k] for k in range(plant.nu)], base)
    xdot = plant.dynamics([x[i] for i in range(plant.nx)], u, plant.evaluate(base))
    return ca.Function("ode", [x, tau], [ca.vertcat(*xdot)])


def _guesses(plant, x0, bound, t_guess):
    """Initial guesses (T, tau as a function of s = k/N in [0, 1]); x starts on the straight line to 0.

    Three input shapes at three time scales: full input against the first nu states (the
    directly actuated ones on the rigid body; a heuristic elsewhere) reversing half-way as a
    cosine, the same held, and zero.
    """
    signs = -np.sign(np.asarray(x0, float)[:plant.nu])
    signs[signs == 0] = 1.0
    out = []
    for scale in (1.0, 2.0, 0.5):
        out.append((scale * t_guess, lambda s, sg=signs: sg * bound * np.cos(np.pi * s)))
        out.append((scale * t_guess, lambda s, sg=signs: sg * bound))
        out.append((scale * t_guess, lambda s: np.zeros(plant.nu)))
    return out


def _estimate(plant, x0, bound, values):
    """A time scale for the first guess: the time to cancel the directly actuated states at full input."""
    base = dict(zip(plant.param_names, values))
    rate = np.abs(np.array([float(v) for v in plant.normalised([bound] * plant.nu, base)]))
    return max(1e-3, float(np.max(np.abs(np.asarray(x0, float)[:plant.nu]) / rate)) * 2.0)


def min_time(plant, x0, tau_max, radius: float = 0.0, intervals: int = 200, values=None,
             rk4_substeps: int = 1, max_guesses: int | None = None) -> MinTime:
    """The minimum time to reach |x| <= ``radius`` from ``x0`` with every |tau_k| <= ``tau_max``.

    Parameters
    ----------
    plant : `design.plant.Plant`, e.g. ``design.rigid_body.rigid_body()``.
    x0 : the initial state, one value per plant state.
    tau_max : the bound on every physical input (the rigid body: N m).
    radius : the target ball's radius, in the state's unit; 0 asks for the origin.
    intervals : N, the number of piecewise-constant input intervals (and shooting nodes).
    values : the plant's parameter values (default: its own, else its defaults).

    Examples
    --------
    A body with j2 = j3 spinning about axis 1 only: x1' = tau1/j1, so T = j1 |x1| / tau_max.

    >>> from design.rigid_body import rigid_body
    >>> r = min_time(rigid_body((900, 600, 600)), (0.1, 0, 0), 50, intervals=10)
    >>> round(r.t_min, 6)
    1.8
    """
    values = tuple(plant.check(values if values is not None else plant.numeric_values))
    x0 = np.asarray(x0, float)
    if x0.shape != (plant.nx,) or not np.all(np.isfinite(x0)):
        raise RbsteerError(f"--x0 needs {plant.nx} finite values ({', '.join(plant.state_names)})")
    if not (math.isfinite(tau_max) and tau_max > 0):
        raise RbsteerError(f"--tau-max must be > 0, got {tau_max}")
    if not (math.isfinite(radius) and radius >= 0):
        raise RbsteerError(f"--radius must be >= 0, got {radius}")
    if intervals < 2:
        raise RbsteerError(f"--intervals must be >= 2, got {intervals}")
    if np.linalg.norm(x0) <= radius:
        raise RbsteerError(f"x0 is already within |x| <= {radius}: the minimum time is 0")
    ode = _ode(plant, values)
    N, nx, nu = intervals, plant.nx, plant.nu
    t_guess = _estimate(plant, x0, tau_max, values)
    guesses = _guesses(plant, x0, tau_max, t_guess)[:max_guesses]
    best, converged = None, 0
    with progress.steps(len(guesses) + 1, "mintime"):
        for i, (T0, tau0) in enumerate(guesses):
            progress.step(f"IPOPT from initial guess {i + 1} of {len(guesses)} (T = {T0:.3g} s)")
            sol = _solve(ode, x0, tau_max, radius, N, nx, nu, rk4_substeps, T0, tau0)
            if sol is None:
                continue
            converged += 1
            if best is None or sol[0] < best[0]:
                best = sol
        if best is None:
            raise RbsteerError(f"IPOPT found no feasible steering from x0 = {tuple(x0)} in {len(guesses)} initial "
                               "guesses (is the state reachable with these inputs?)")
        progress.step("checking the best input with CVODES")
        T, X, U = best
        t = np.linspace(0.0, T, N + 1)
        x_end = _cvodes_check(ode, x0, U, T / N)
    by_input = switching_times(t, U, plant.input_names, tau_max)
    switches = tuple(sorted(v for vs in by_input.values() for v in vs))
    end_error = max(0.0, float(np.linalg.norm(x_end)) - radius)
    return MinTime(float(T), t, X, U, switches, end_error, tuple(float(v) for v in x_end), len(guesses),
                   converged, plant.input_names, plant.state_names, by_input)


def _solve(ode, x0, bound, radius, N, nx, nu, substeps, T0, tau0):
    """One IPOPT solve from the guess (T0, tau0(s)); (T, X, U) or None if it did not converge."""
    opti = ca.Opti()
    T = opti.variable()
    X = opti.variable(nx, N + 1)
    U = opti.variable(nu, N)
    h = T / N
    f = lambda x, u: ode(x, u)  # noqa: E731
    for k in range(N):
        opti.subject_to(X[:, k + 1] == _rk4(f, X[:, k], U[:, k], h / substeps, substeps))
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(opti.bounded(-bound, ca.vec(U), bound))
    opti.subject_to(opti.bounded(1e-6, T, 1e6))
    if radius > 0:
        opti.subject_to(ca.sumsqr(X[:, N]) <= radius**2)
    else:
        opti.subject_to(X[:, N] == 0)
    opti.minimize(T)
    opti.set_initial(T, T0)
    U0 = np.column_stack([tau0(k / N) for k in range(N)])
    opti.set_initial(U, U0)
    opti.set_initial(X, np.outer(x0, np.linspace(1.0, 0.0, N + 1)))
    opti.solver("ipopt", {"print_time": False, "expand": True}, IPOPT_OPTIONS)
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    return float(sol.value(T)), np.asarray(sol.value(X)).reshape(nx, N + 1).T, \
        np.asarray(sol.value(U)).reshape(nu, N).T


def _cvodes_check(ode, x0, U, h):
    """x(T) by CVODES with the optimal input held on each interval."""
    x, tau = ca.SX.sym("x", ode.size1_in(0)), ca.SX.sym("tau", ode.size1_in(1))
    F = ca.integrator("check", "cvodes", {"x": x, "p": tau, "ode": ode(x, tau)}, 0.0, h, CVODES_OPTIONS)
    z = np.array(x0, float)
    for k in range(U.shape[0]):
        z = F(x0=z, p=U[k])["xf"].full().ravel()
    return z

"""The minimum time to steer a plant's state to a ball around the origin under per-axis input bounds.

A free-final-time optimal control problem, built from the `Plant`'s own dynamics
and input map, solved by IPOPT (`casadi.nlpsol`):

    minimise T  subject to  x' = f(x) + G(x) u(tau),  x(0) = x0,  |tau_k| <= tau_max,
                            |x(T)| <= radius  (x(T) = 0 when radius is 0),

with tau piecewise constant on N equal intervals of length T/N and the dynamics
by multiple shooting: one RK4 step per interval (`rk4_substeps` sub-steps). The
NLP is built once per plant structure, N and kind of target (`MinTimeSolver`),
with x0 and the plant's parameters as NLP parameters and the bound as variable
bounds, so many bodies, starts and bounds reuse one solver. The problem is
non-convex: it is first solved on `COARSE_INTERVALS` intervals from several
initial guesses, and the best coarse solutions, interpolated, start the fine
solve (from every guess at N, as the coarse step is skipped, when N is small or
no refined start converges). The optimal input is then re-integrated by CVODES
(abstol 1e-12, reltol 1e-10), a different integrator from the one the optimiser
saw; ``end_error`` is how far that end state lies outside the target ball.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from design.errors import RbsteerError

from . import progress

__all__ = ["MinTime", "MinTimeSolver", "min_time", "switching_times", "CVODES_OPTIONS", "IPOPT_OPTIONS",
           "WARM_IPOPT_OPTIONS", "COARSE_INTERVALS", "REFINE_MARGIN"]

CVODES_OPTIONS = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 1_000_000}
IPOPT_OPTIONS = {"tol": 1e-10, "acceptable_tol": 1e-8, "max_iter": 3000, "print_level": 0, "sb": "yes"}
#: The fine solve starts from a coarse solution whose inputs sit on their bounds: a small barrier
#: parameter and bound push keep IPOPT there instead of pushing the start into the interior
#: (about 23 iterations instead of 130 at N = 200).
WARM_IPOPT_OPTIONS = {**IPOPT_OPTIONS, "mu_init": 1e-4, "bound_push": 1e-8, "bound_frac": 1e-8}
#: The intervals of the coarse solves that pick the basin. Their times are within 0.05% of the
#: 200-interval ones; at 20 intervals (0.23 s each on a 4.5 s manoeuvre) one body at 500 N m
#: showed only the worse of its two minima (4.584 s against 4.540 s).
COARSE_INTERVALS = 40
#: Coarse local minima within this fraction of the best are each refined (the coarse times of
#: one basin are within 0.1% of its fine time; minima 1% apart occur, as above).
REFINE_MARGIN = 0.02
_MAX_REFINED = 3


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


def _ode(plant):
    """(x, tau, values) -> x' as a CasADi Function: the plant's dynamics with its input map, the
    plant's parameters (in the order of ``plant.param_names``) an argument."""
    x, tau = ca.SX.sym("x", plant.nx), ca.SX.sym("tau", plant.nu)
    pv = ca.SX.sym("values", len(plant.param_names))
    base = dict(zip(plant.param_names, ca.vertsplit(pv)))
    u = plant.normalised(ca.vertsplit(tau), base)
    xdot = plant.dynamics(ca.vertsplit(x), u, plant.evaluate(base))
    return ca.Function("ode", [x, tau, pv], [ca.vertcat(*xdot)])


def _rk4(ode, x, u, pv, h, n):
    for _ in range(n):
        k1 = ode(x, u, pv)
        k2 = ode(x + h / 2 * k1, u, pv)
        k3 = ode(x + h / 2 * k2, u, pv)
        k4 = ode(x + h * k3, u, pv)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@dataclass(frozen=True)
class _Nlp:
    """One transcription: the IPOPT solver and the decision vector w packed from and unpacked to (T, X, U)."""

    solver: ca.Function
    pack: ca.Function  # (T, X (nx, N+1), U (nu, N)) -> w
    unpack: ca.Function  # w -> (T, X, U)
    n_g: int
    lock: threading.Lock  # one solve at a time: a solver's stats belong to its last call


@lru_cache(maxsize=16)
def _nlp(plant, N: int, ball: bool, substeps: int, warm: bool) -> _Nlp:
    """The NLP for a plant structure (its values None), N intervals, a ball (else the origin) target.

    Parameters p = (x0, target, plant values); g = (shooting defects, x(0) - x0, terminal: x(T) - target or
    its square norm); the input bound and the ball's radius enter as bounds, so nothing here depends on a
    solve's numbers.
    """
    nx, nu, npar = plant.nx, plant.nu, len(plant.param_names)
    ode = _ode(plant)
    T, X, U = ca.SX.sym("T"), ca.SX.sym("X", nx, N + 1), ca.SX.sym("U", nu, N)
    x0, ref, pv = ca.SX.sym("x0", nx), ca.SX.sym("target", nx), ca.SX.sym("values", npar)
    xk, uk, hk = ca.SX.sym("xk", nx), ca.SX.sym("uk", nu), ca.SX.sym("h")
    step = ca.Function("step", [xk, uk, hk, pv], [_rk4(ode, xk, uk, pv, hk, substeps)])
    X_next = step.map(N)(X[:, :N], U, T / N / substeps, pv)
    g = [ca.vec(X[:, 1:] - X_next), X[:, 0] - x0, ca.sumsqr(X[:, N] - ref) if ball else X[:, N] - ref]
    w = ca.vertcat(T, ca.vec(X), ca.vec(U))
    nlp = {"x": w, "p": ca.vertcat(x0, ref, pv), "f": T, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("mintime", "ipopt", nlp,
                       {"print_time": False, "ipopt": WARM_IPOPT_OPTIONS if warm else IPOPT_OPTIONS})
    return _Nlp(solver, ca.Function("pack", [T, X, U], [w]), ca.Function("unpack", [w], [T, X, U]),
                int(nlp["g"].numel()), threading.Lock())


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


class MinTimeSolver:
    """The minimum-time problem for one plant structure, ``intervals`` and ``radius``, built once.

    `solve` takes the start, the bound and the plant's parameter values, so a campaign over
    many bodies reuses one pair of IPOPT solvers (built on the first use of a plant structure,
    N, kind of target and sub-steps, and shared by every solver of the same four in the process).

    Examples
    --------
    A body with j2 = j3 spinning about axis 1 only: x1' = tau1/j1, so T = j1 |x1| / tau_max.

    >>> from design.rigid_body import rigid_body
    >>> s = MinTimeSolver(rigid_body(), intervals=10)
    >>> [round(s.solve((0.1, 0, 0), 50, values=(j1, 600, 600)).t_min, 6) for j1 in (900, 1000)]
    [1.8, 2.0]
    """

    def __init__(self, plant, intervals: int = 200, radius: float = 0.0, rk4_substeps: int = 1):
        if not (math.isfinite(radius) and radius >= 0):
            raise RbsteerError(f"--radius must be >= 0, got {radius}")
        if intervals < 2:
            raise RbsteerError(f"--intervals must be >= 2, got {intervals}")
        if rk4_substeps < 1:
            raise RbsteerError(f"rk4_substeps must be >= 1, got {rk4_substeps}")
        self.plant, self.intervals, self.radius, self.rk4_substeps = plant, int(intervals), float(radius), rk4_substeps
        self._structure = dataclasses.replace(plant, values=None)  # the NLP's cache key: values are parameters
        self._ode = _ode(self._structure)

    def solve(self, x0, tau_max, values=None, max_guesses: int | None = None, target=None) -> MinTime:
        """The minimum time from ``x0`` to ``target`` (None: the origin; within the solver's radius of it) with
        every |tau_k| <= ``tau_max`` on the body ``values`` (default: the plant's own, else its defaults);
        `min_time`'s result."""
        plant, radius, N = self.plant, self.radius, self.intervals
        values = tuple(plant.check(values if values is not None else plant.numeric_values))
        x0 = np.asarray(x0, float)
        if x0.shape != (plant.nx,) or not np.all(np.isfinite(x0)):
            raise RbsteerError(f"--x0 needs {plant.nx} finite values ({', '.join(plant.state_names)})")
        ref = np.zeros(plant.nx) if target is None else np.asarray(target, float)
        if ref.shape != (plant.nx,) or not np.all(np.isfinite(ref)):
            raise RbsteerError(f"the target needs {plant.nx} finite values ({', '.join(plant.state_names)})")
        if not (math.isfinite(tau_max) and tau_max > 0):
            raise RbsteerError(f"--tau-max must be > 0, got {tau_max}")
        if np.linalg.norm(x0 - ref) <= radius:
            raise RbsteerError(f"x0 is already within {radius} of the target: the minimum time is 0")
        p = np.concatenate([x0, ref, values])
        guesses = _guesses(plant, x0 - ref, tau_max, _estimate(plant, x0 - ref, tau_max, values))[:max_guesses]
        coarse = N >= 2 * COARSE_INTERVALS
        with progress.steps(len(guesses) + 2, "mintime"):
            found = self._from_guesses(COARSE_INTERVALS if coarse else N, guesses, x0, ref, p, tau_max)
            converged, best = len(found), None
            progress.step(f"IPOPT on {N} intervals from the best coarse minima")
            if coarse and found:
                refined = [self._run(N, True, p, tau_max, _interpolated(s, N)) for s in _candidates(found)]
                best = min((s for s in refined if s is not None), key=lambda s: s[0], default=None)
                if best is None:  # no refined start converged: every guess at N, as without the coarse step
                    found = self._from_guesses(N, guesses, x0, ref, p, tau_max)
                    converged = len(found)
            if best is None:
                best = min(found, key=lambda s: s[0], default=None)
            if best is None:
                raise RbsteerError(f"IPOPT found no feasible steering from x0 = {tuple(float(v) for v in x0)} in "
                                   f"{len(guesses)} initial guesses (is the state reachable with these inputs?)")
            progress.step("checking the best input with CVODES")
            T, X, U = best
            t = np.linspace(0.0, T, N + 1)
            x_end = _cvodes_check(self._ode, x0, U, T / N, values)
        by_input = switching_times(t, U, plant.input_names, tau_max)
        switches = tuple(sorted(v for vs in by_input.values() for v in vs))
        end_error = max(0.0, float(np.linalg.norm(np.asarray(x_end) - ref)) - radius)
        return MinTime(float(T), t, X, U, switches, end_error, tuple(float(v) for v in x_end), len(guesses),
                       converged, plant.input_names, plant.state_names, by_input)

    def _from_guesses(self, n, guesses, x0, ref, p, bound) -> list:
        """The converged solutions on n intervals from each cold guess (T0, tau0(s)), x on the line to ref."""
        out = []
        for i, (T0, tau0) in enumerate(guesses):
            progress.step(f"IPOPT from initial guess {i + 1} of {len(guesses)} on {n} intervals (T = {T0:.3g} s)")
            U0 = np.array([tau0(k / n) for k in range(n)], float).reshape(n, -1)
            X0 = ref + np.outer(np.linspace(1.0, 0.0, n + 1), x0 - ref)
            sol = self._run(n, False, p, bound, (T0, X0, U0))
            if sol is not None:
                out.append(sol)
        return out

    def _run(self, n, warm, p, bound, start):
        """One IPOPT solve on n intervals from start = (T, X (n+1, nx), U (n, nu)); (T, X, U) or None."""
        nlp = _nlp(self._structure, n, self.radius > 0, self.rk4_substeps, warm)
        T0, X0, U0 = start
        nx, nu = X0.shape[1], U0.shape[1]
        lbx = nlp.pack(1e-6, np.full((nx, n + 1), -np.inf), np.full((nu, n), -bound))
        ubx = nlp.pack(1e6, np.full((nx, n + 1), np.inf), np.full((nu, n), bound))
        lbg, ubg = np.zeros(nlp.n_g), np.zeros(nlp.n_g)
        if self.radius > 0:  # the last constraint is |x(T) - target|^2 <= radius^2
            lbg[-1], ubg[-1] = -np.inf, self.radius ** 2
        with nlp.lock:
            sol = nlp.solver(x0=nlp.pack(T0, X0.T, U0.T), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            ok = nlp.solver.stats()["success"]
        if not ok:
            return None
        T, X, U = nlp.unpack(sol["x"])
        return float(T), X.full().T, U.full().T


def _candidates(found) -> list:
    """The coarse solutions worth refining: the best of each local minimum within REFINE_MARGIN of the best."""
    out, best = [], min(s[0] for s in found)
    for s in sorted(found, key=lambda s: s[0]):
        if s[0] > best * (1 + REFINE_MARGIN) or len(out) == _MAX_REFINED:
            break
        if not any(abs(s[0] - o[0]) <= 1e-6 * o[0] for o in out):
            out.append(s)
    return out


def _interpolated(sol, n):
    """A coarse (T, X, U) on n intervals: X linear in time, each interval the input of the coarse one it lies in."""
    T, X, U = sol
    nc = U.shape[0]
    s, sc = np.linspace(0.0, 1.0, n + 1), np.linspace(0.0, 1.0, nc + 1)
    Xn = np.column_stack([np.interp(s, sc, X[:, i]) for i in range(X.shape[1])])
    Un = U[np.minimum(((np.arange(n) + 0.5) / n * nc).astype(int), nc - 1)]
    return T, Xn, Un


def min_time(plant, x0, tau_max, radius: float = 0.0, intervals: int = 200, values=None,
             rk4_substeps: int = 1, max_guesses: int | None = None, target=None) -> MinTime:
    """The minimum time to reach |x - target| <= ``radius`` from ``x0`` with every |tau_k| <= ``tau_max``.

    One `MinTimeSolver(plant, intervals, radius, rk4_substeps).solve(x0, tau_max, values)`; the
    NLP is built on the first call for a plant structure and N, and reused after.

    Parameters
    ----------
    plant : `design.plant.Plant`, e.g. ``design.rigid_body.rigid_body()``.
    x0 : the initial state, one value per plant state.
    tau_max : the bound on every physical input (the rigid body: N m).
    radius : the target ball's radius, in the state's unit; 0 asks for the origin.
    intervals : N, the number of piecewise-constant input intervals (and shooting nodes).
    values : the plant's parameter values (default: its own, else its defaults).
    max_guesses : try only the first this many initial guesses (default: all nine).
    target : the state to reach (default: the origin, rest), e.g. an NMPC design's set point.

    Examples
    --------
    A body with j2 = j3 spinning about axis 1 only: x1' = tau1/j1, so T = j1 |x1| / tau_max.

    >>> from design.rigid_body import rigid_body
    >>> r = min_time(rigid_body((900, 600, 600)), (0.1, 0, 0), 50, intervals=10)
    >>> round(r.t_min, 6)
    1.8
    """
    return MinTimeSolver(plant, intervals, radius, rk4_substeps).solve(x0, tau_max, values, max_guesses, target)


def _cvodes_check(ode, x0, U, h, values):
    """x(T) by CVODES with the optimal input held on each interval."""
    x, tau = ca.SX.sym("x", ode.size1_in(0)), ca.SX.sym("tau", ode.size1_in(1))
    rhs = ode(x, tau, ca.DM(values))
    F = ca.integrator("check", "cvodes", {"x": x, "p": tau, "ode": rhs}, 0.0, h, CVODES_OPTIONS)
    z = np.array(x0, float)
    for k in range(U.shape[0]):
        z = F(x0=z, p=U[k])["xf"].full().ravel()
    return z

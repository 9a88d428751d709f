"""Monte Carlo closed-loop runs from random initial states in a ball, all in CasADi (x(0) varies only).

`rbsteer sweep` now runs `rbsteer.campaign` (body, noise, delay, the generated C); this
module keeps the x(0)-only sweep, `initial_states` and the report's constants, which the
campaign shares. The controller's and the body's parameters go to ``map(fold)`` as one
column a run, which is safe only because every run has the same ones: with bodies that
differ per run those columns did not reach their runs (the C and CasADi paths parted at
1e-3), so the campaign wraps its fold in a Function of one run's columns before mapping.

Each run is the sampled closed loop of `codegen.sampled` (the controller through
the `step` Function exported to C, the plant by RK4 between samples), folded
over the samples with CasADi so only the end state and two running statistics
are kept: V at the last sample and the largest increase of V between two
samples. The runs are evaluated in parallel with CasADi `map` over threads.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from codegen.lowering import lower
from codegen.sampled import sample_function
from design.errors import RbsteerError

from .simulate import make_setup, with_true_plant

__all__ = ["SweepReport", "initial_states", "sweep", "V_INCREASE_TOL", "QUANTILES"]

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: V counts as non-increasing at a sample when V_next - V <= this x max(1, V) (rounding).
V_INCREASE_TOL = 1e-12


@dataclass
class SweepReport:
    design: str
    samples: int
    radius: float
    seed: int
    t_final: float
    dt: float
    tol: float
    final_norm: dict  # quantile -> |x| at t_final
    final_states: dict  # state name -> {quantile -> |x_i| at t_final}
    fraction_converged: float  # |x(t_final)| < tol
    fraction_v_nonincreasing: float
    worst: dict  # the run ending farthest from the origin
    seconds: float
    settle_time: dict | None = None  # quantile -> time from which |x| < tol to the end, over the runs that settle
    tau_max: float | None = None
    body: list | None = None  # the true plant's parameters, when not the controller's

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d.pop("seconds")
        return d


def initial_states(n: int, radius: float, seed: int, dim: int = 3) -> np.ndarray:
    """n points uniform in the ball |x| <= radius in R^dim (seeded, reproducible)."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, dim))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * radius * rng.uniform(size=(n, 1)) ** (1 / dim)


def _fold(setup, steps: int) -> ca.Function:
    low = lower(setup.design)
    samp = sample_function(low, bound=setup.bound)
    d = setup.design
    nx = d.plant.nx
    x, xi = ca.SX.sym("x", nx), ca.SX.sym("xi", low.nxi)
    V_prev, worst_inc = ca.SX.sym("V"), ca.SX.sym("inc")
    k, last = ca.SX.sym("k"), ca.SX.sym("last")  # samples done; the last sample with |x| >= tol
    p, j, dt = ca.SX.sym("p", low.np), ca.SX.sym("pp", len(d.plant.params)), ca.SX.sym("dt")
    x_next, xi_next, _ = samp(x, xi, p, j, dt)
    params = setup.params
    e = d.errors([x_next[i] for i in range(nx)], [xi_next[i] for i in range(low.nxi)], params)
    V_next = d.V(list(e), params)
    inc = (V_next - V_prev) / ca.fmax(1, V_prev)
    last_next = ca.if_else(ca.norm_2(x_next) >= setup.tol, k + 1, last)
    z = ca.vertcat(x, xi, V_prev, worst_inc, k, last)
    z_next = ca.vertcat(x_next, xi_next, V_next, ca.fmax(worst_inc, inc), k + 1, last_next)
    one = ca.Function("one", [z, p, j, dt], [z_next])
    return one.fold(steps)


def _V0(setup, x0s):
    d = setup.design
    params = setup.params
    return np.array([float(d.V(list(d.errors(list(x0), list(setup.xi0), params)), params)) for x0 in x0s])


def sweep(design, samples: int = 100, radius: float = 0.5, seed: int = 0, t_final: float | None = None,
          dt: float = 1e-3, tol: float = 1e-3, threads: int | None = None, progress: bool = False,
          tau_max: float | None = None, body=None) -> SweepReport:
    """Run ``samples`` closed loops from random x(0) in a ball of ``radius`` (xi(0) = the design's).

    ``tau_max`` clips every physical input per axis; ``body`` is the true plant's parameters
    (the controller keeps the plant's own); see `rbsteer.simulate.with_true_plant`.
    """
    if samples < 1:
        raise RbsteerError(f"--samples must be >= 1, got {samples}")
    if not (math.isfinite(radius) and radius > 0):
        raise RbsteerError(f"--radius must be > 0, got {radius}")
    setup = with_true_plant(make_setup(design, t_final=t_final, mode="sampled", dt=dt), body=body,
                            tau_max=tau_max, tol=tol)
    steps = int(round(setup.t_final / dt))
    nx = design.plant.nx
    x0s = initial_states(samples, radius, seed, nx)
    threads = threads or os.cpu_count() or 1
    fold = _fold(setup, steps)
    nxi = len(design.xi_names)
    z0 = np.hstack([x0s, np.tile(np.array(setup.xi0, float), (samples, 1)), _V0(setup, x0s)[:, None],
                    np.full((samples, 1), -np.inf), np.zeros((samples, 1)),
                    np.where(np.linalg.norm(x0s, axis=1) >= tol, 0.0, -1.0)[:, None]])
    chunk = max(1, min(samples, max(threads, samples // 20)))
    mapped = {}
    out = []
    t0 = time.perf_counter()
    for start in range(0, samples, chunk):
        block = z0[start:start + chunk]
        n = len(block)
        if n not in mapped:
            mapped[n] = fold.map(n, "thread", threads)
        P = np.tile(np.array(setup.pvec, float)[:, None], (1, n))
        J = np.tile(np.array(setup.true_params, float)[:, None], (1, n))
        out.append(mapped[n](block.T, P, J, np.full((1, n), dt)).full().T)
        if progress:
            _progress(start + n, samples, time.perf_counter() - t0)
    if progress:
        sys.stderr.write("\n")
    seconds = time.perf_counter() - t0
    Z = np.vstack(out)
    xf = Z[:, :nx]
    dist = np.linalg.norm(xf, axis=1)
    w = int(np.argmax(dist))
    last = Z[:, nx + nxi + 3]
    settle = np.where(last < steps, (last + 1) * dt, np.inf)

    def quantiles(v):
        return {str(q): float(np.quantile(v, q)) for q in QUANTILES}

    return SweepReport(
        design.name, samples, radius, seed, setup.t_final, dt, tol,
        quantiles(dist),
        {n: quantiles(np.abs(xf[:, i])) for i, n in enumerate(design.plant.state_names)},
        float(np.mean(dist < tol)),
        float(np.mean(Z[:, nx + nxi + 1] <= V_INCREASE_TOL)),
        {"x0": [float(v) for v in x0s[w]], "x_final": [float(v) for v in xf[w]], "norm_final": float(dist[w])},
        seconds, quantiles(settle[settle < np.inf]) if np.any(settle < np.inf) else None, setup.tau_max,
        None if setup.body is None else list(setup.body))


def _progress(done, total, elapsed):
    if not sys.stderr.isatty() or elapsed < 1.0:
        return
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs, {elapsed:.1f} s")
    sys.stderr.flush()

"""Campaigns of an NMPC design: its generated C step (or the Python reference) on the runs a campaign draws.

The runs are `rbsteer.campaign.draw_runs`'s, so a closed-form law and an NMPC design of one
campaign fly the same bodies from the same x(0). The controller runs at its own sample period,
is given the true x plus each run's noise at every sample (a ``(samples, nx)`` array of
``np.random.default_rng(run.seed)``, the numbers `design.rti.closed_loop` draws for
``rbsteer simulate --seed``), and its torque, clipped to ``--tau-max`` per axis, reaches the
body ``--delay`` gyro samples into the sample (held before by the previous torque). Its own
bound, the gain ``tau_max``, is set to ``--tau-max`` as `rbsteer robustness` sets it. An NMPC
design has no Lyapunov function, so "V non-increasing" is not reported for it. ``backend="c"``
runs `harness.nmpc_runs` in one process a thread; ``"casadi"`` runs `design.rti.closed_loop`.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from design.errors import RbsteerError

from .campaign import MAX_DELAY, Outcome, _progress, _summary, _write_runs, check_options, draw_runs
from .nmpc_sim import check_run

__all__ = ["NmpcSetup", "run_nmpc_campaign", "in_blocks", "finish"]


@dataclass(frozen=True)
class NmpcSetup:
    """What a campaign's report and its runs need of an NMPC campaign (as `rbsteer.simulate.Setup` for a law)."""

    design: object
    plant_params: tuple
    params: tuple  # the controller's run-time vector
    t_final: float
    dt: float
    tol: float
    tau_max: float | None
    noise: float
    delay: int  # gyro samples
    lag: float  # s
    body: tuple | None = None

    @property
    def true_params(self) -> tuple:
        return self.body if self.body is not None else self.plant_params

    @property
    def samples(self) -> int:
        return int(round(self.t_final / self.dt))


def _setup(design, t_final, dt, tol, tau_max, body, noise, delay, gyro_dt) -> NmpcSetup:
    pl = design.plant
    if not 0 <= delay <= MAX_DELAY:
        raise RbsteerError(f"--delay must be in 0..{MAX_DELAY} samples, got {delay}")
    lag = delay * (1e-3 if gyro_dt is None else gyro_dt)
    t_final, dt = check_run(design, t_final, dt, tol, tau_max, noise, lag)
    plant_params = tuple(pl.numeric_values)
    gains = dict(design.default_gains)
    if tau_max is not None:
        gains["tau_max"] = float(tau_max)
    params = tuple(plant_params) + tuple(float(gains[n]) for n in design.gain_names)
    if not design.vector_valid(params):
        raise RbsteerError(f"design {design.name}: --tau-max {tau_max:g} breaks its gains' rules")
    return NmpcSetup(design, plant_params, params, float(t_final), float(dt), float(tol),
                     None if tau_max is None else float(tau_max), float(noise), int(delay), float(lag),
                     None if body is None else tuple(pl.check(body)))


def _noise(setup: NmpcSetup, run):
    if setup.noise <= 0:
        return None
    return setup.noise * np.random.default_rng(run.seed).standard_normal((setup.samples, setup.design.plant.nx))


def _run_c(setup, runs, threads, progress, cc=None):
    from harness.nmpc_runs import build_nmpc_runner

    with tempfile.TemporaryDirectory() as tmp:
        runner = build_nmpc_runner(setup.design, Path(tmp), cc)

        def one(block):
            noise = None if setup.noise <= 0 else np.stack([_noise(setup, r) for r in block])
            return runner.batch(setup.params, [(r.body, r.x0) for r in block], setup.samples, setup.dt, noise,
                                setup.tol, setup.lag, setup.tau_max)

        out, seconds = in_blocks(one, runs, threads, 50, progress)
    # a torque that is not finite makes the peak infinite: the report shows it (the codes count only codes)
    return [Outcome(list(r.x_end), _norm(r.x_end), r.settled_at * setup.dt if r.settled_at >= 0 else None, None,
                    math.inf if r.non_finite else r.peak, r.non_ok) for r in out], seconds


def in_blocks(one, runs, threads: int, most: int, progress) -> tuple[list, float]:
    """``one(block)`` over blocks of at most ``most`` runs on ``threads`` threads (each a harness process): the
    results in run order, and the seconds from the first block to the last."""
    t0 = time.perf_counter()
    per = max(1, min(most, -(-len(runs) // threads)))
    out = []
    with ThreadPoolExecutor(threads) as pool:
        for res in pool.map(one, [runs[i:i + per] for i in range(0, len(runs), per)]):
            out += res
            _progress(progress, len(out), len(runs), t0)
    return out, time.perf_counter() - t0


def _run_casadi(setup, runs, progress):
    from design.rti import closed_loop, lower_nmpc

    low = lower_nmpc(setup.design)
    out = []
    t0 = time.perf_counter()
    for r in runs:
        with np.errstate(all="ignore"):  # a state that overflows is a result (it does not settle)
            cl = closed_loop(low, r.x0, setup.t_final, dt=setup.dt, params=setup.params, true_params=r.body,
                             tau_max=setup.tau_max, noise=setup.noise, seed=r.seed, lag=setup.lag)
        xf = [float(v) for v in cl.x[-1]]
        out.append(Outcome(xf, _norm(xf), cl.settle_time(setup.tol), None,
                           float(np.max(np.abs(cl.tau))) if len(cl.tau) else 0.0, 0))
        _progress(progress, len(out), len(runs), t0)
    return out, time.perf_counter() - t0


def _norm(x) -> float:
    v = float(np.linalg.norm(x))
    return v if math.isfinite(v) else math.inf


def run_nmpc_campaign(design, samples: int = 100, radius: float = 0.5, seed: int = 0, t_final: float | None = None,
                      dt: float | None = None, tol: float = 1e-3, tau_max: float | None = None, body=None,
                      body_spread: float = 0.0, noise: float = 0.0, delay: int = 0, gyro_dt: float | None = None,
                      backend: str = "c", threads: int | None = None, progress: bool = False, out=None,
                      design_arg: str | None = None, keep_outcomes: bool = False, x0=None, **_dask):
    """`rbsteer.campaign.run_campaign` for an NMPC design (its arguments; the Dask ones are not used: the runs
    go to this process's threads, one harness process each). ``x0``: every run starts there (else drawn)."""
    check_options(samples, radius, body_spread, delay, backend)
    setup = _setup(design, t_final, dt, tol, tau_max, body, noise, delay, gyro_dt)
    runs = draw_runs(setup, samples, radius, seed, body_spread, x0=x0)
    threads = threads or os.cpu_count() or 1
    outcomes, seconds = (_run_c(setup, runs, threads, progress) if backend == "c"
                         else _run_casadi(setup, runs, progress))
    return finish(setup, runs, outcomes, seconds, backend, threads, out, design_arg or design.name, radius, seed,
                  body_spread, keep_outcomes)


def finish(setup, runs, outcomes, seconds, backend, threads, out, design_arg, radius, seed, body_spread, keep):
    """The report of a campaign run by harness processes (``backend`` c) or the Python reference; ``out``: a
    path for one JSON line a run."""
    if out is not None:
        _write_runs(out, setup, runs, outcomes)
    rep = _summary(setup, design_arg, backend, runs, outcomes, radius, seed, body_spread, seconds, keep)
    rep.executor = (f"this process, {threads} harness process{'es' if threads > 1 else ''} of the generated C"
                    if backend == "c" else "this process, the Python reference (CasADi's virtual machine)")
    rep.extra["lag"] = setup.lag
    return rep

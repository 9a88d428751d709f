"""Campaigns of a composition: its estimator and controller in their generated C (or the Python reference).

The runs are `rbsteer.campaign.draw_runs`'s (the same bodies and x(0) as every design of the
campaign flies); each run's gyro noise is `harness.noise`'s stream of its seed, drawn in C by
harness/composed.c and in Python by `rbsteer.composed_sim` alike, so ``--backend casadi`` is the
same runs through CasADi's virtual machine. The estimator runs at the gyros' 1 ms, the controller at
its own sample, the torque clipped to ``--tau-max`` (a planner's own bound, the gain ``tau_max``, set
to it) and reaching the body ``--delay`` gyro samples late. The C runs go to one harness process a
core in this process. There is no V of a composition: "V non-increasing" is not reported.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from design.errors import RbsteerError

from .campaign import Outcome, _progress, check_options, draw_runs
from .composed_sim import check_values
from .nmpc_campaign import NmpcSetup, _norm, finish, in_blocks

__all__ = ["run_composed_campaign", "CHECK_AT", "COUPLING_TOL"]

#: When the couplings are checked against the true body (issue 18 §5: within 2% by t = 10 s).
CHECK_AT = 10.0
COUPLING_TOL = 0.02


def _setup(c, t_final, tol, tau_max, body, noise, delay) -> NmpcSetup:
    t_final = check_values(c, t_final, tol, tau_max, noise, delay)
    p = c.controller_defaults(tau_max)
    return NmpcSetup(c, tuple(c.plant.numeric_values), tuple(float(v) for v in p), float(t_final), c.gyro_dt,
                     float(tol), None if tau_max is None else float(tau_max), float(noise), int(delay),
                     delay * c.gyro_dt, None if body is None else tuple(c.plant.check(body)))


def _run_c(setup, runs, threads, progress, real="double"):
    from harness.composed_runs import build_composed_runner

    c = setup.design
    with tempfile.TemporaryDirectory() as tmp:
        runner = build_composed_runner(c, Path(tmp), real=real)

        check = min(setup.samples, int(round(CHECK_AT / c.gyro_dt))) - 1

        def one(block):
            return runner.batch(setup.params, [(r.body, r.x0, r.seed) for r in block], setup.samples, setup.tol,
                                setup.delay, setup.tau_max, setup.noise, check=check)

        res, seconds = in_blocks(one, runs, threads, 25, progress)
    outcomes = [Outcome(list(r.x_end), _norm(r.x_end), r.settled_at * setup.dt if r.settled_at >= 0 else None, None,
                        float("inf") if r.non_finite else r.peak, r.non_ok_estimator + r.non_ok_controller)
                for r in res]
    return outcomes, res, seconds


def _run_casadi(setup, controller, runs, progress):
    from .composed_sim import simulate_composed

    outcomes, res = [], []
    t0 = time.perf_counter()
    for r in runs:
        cr = simulate_composed(setup.design, controller, x0=r.x0, t_final=setup.t_final, body=r.body,
                               tau_max=setup.tau_max, noise=setup.noise, seed=r.seed, tol=setup.tol, delay=setup.delay)
        xf = [float(v) for v in cr.x[-1]]
        outcomes.append(Outcome(xf, _norm(xf), cr.settled_at, None, float(np.max(np.abs(cr.tau))), 0))
        res.append(cr)
        _progress(progress, len(outcomes), len(runs), t0)
    return outcomes, res, time.perf_counter() - t0


def run_composed_campaign(design, controller=None, samples: int = 100, radius: float = 0.5, seed: int = 0,
                          t_final: float | None = None, dt: float | None = None, tol: float = 1e-3,
                          tau_max: float | None = None, body=None, body_spread: float = 0.0, noise: float = 0.0,
                          delay: int = 0, gyro_dt: float | None = None, backend: str = "c",
                          threads: int | None = None, progress: bool = False, out=None, design_arg: str | None = None,
                          keep_outcomes: bool = False, x0=None, real: str = "double", **_dask):
    """`rbsteer.campaign.run_campaign` for a composition (its arguments; ``dt`` and ``gyro_dt``, if given, must be
    the composition's gyro sample; the Dask ones are not used). ``controller``: the controller's Python sample
    (its kind's `rbsteer.kinds.KindRuns.reference`), for ``backend="casadi"``. ``real``: the precision of the C
    (float where both parts are validated in it: `design.composition.Composition.precisions`)."""
    c = design
    if real != "double" and backend != "c":
        raise RbsteerError(f"--real {real} flies the generated C: --backend casadi is the double reference")
    if c.precision_refusal(real):
        raise RbsteerError(f"--real {real}: {c.precision_refusal(real)}")
    for name, v in (("--dt", dt), ("the world's gyro sample", gyro_dt)):
        if v is not None and abs(v - c.gyro_dt) > 1e-15:
            raise RbsteerError(f"{c.name}'s estimator runs every {c.gyro_dt:g} s: {name} {v:g} s is not its own")
    check_options(samples, radius, body_spread, delay, backend)
    setup = _setup(c, t_final, tol, tau_max, body, noise, delay)
    runs = draw_runs(setup, samples, radius, seed, body_spread, x0=x0)
    threads = threads or os.cpu_count() or 1
    outcomes, res, seconds = (_run_c(setup, runs, threads, progress, real) if backend == "c"
                              else _run_casadi(setup, controller, runs, progress))
    rep = finish(setup, runs, outcomes, seconds, backend, threads, out, design_arg or c.name, radius, seed,
                 body_spread, keep_outcomes)
    rep.extra["results"] = res  # each run's own figures: the estimates at the end, the re-plans
    if backend == "c":
        rep.figures = dict(_figures(c, runs, res, setup), real=real)
        rep.notes = _notes(rep.figures)
    return rep


def _figures(c, runs, res, setup) -> dict:
    """The estimator's couplings against each run's true body at `CHECK_AT` s (or the end of a shorter run), the
    re-plans and refusals, and the slowest estimator and controller steps of the campaign."""
    pl, est = c.plant, c.estimator
    nx, names = pl.nx, est.estimated_names
    couplings = [i for i, q in enumerate(est.estimated) if not q.scaled and not q.input]
    within = []
    for r, got in zip(runs, res):
        truth = pl.evaluate(dict(zip(pl.param_names, r.body)))
        errs = [abs(got.out_check[nx + i] / float(est.estimated[i].value(truth)) - 1) for i in couplings]
        within.append(max(errs) <= COUPLING_TOL)
    return {"check_at": min(CHECK_AT, setup.t_final), "couplings": [names[i] for i in couplings],
            "couplings_within": float(np.mean(within)), "coupling_tol": COUPLING_TOL,
            "replans": int(sum(g.replans for g in res)), "refused": int(sum(g.refused for g in res)),
            "estimator_step_max_ns": float(max(g.estimator_ns for g in res)),
            "controller_step_max_ns": float(max(g.controller_ns for g in res))}


def _notes(f: dict) -> tuple:
    real = () if f["real"] == "double" else (f"the generated C in {f['real']}: both parts and the glue (the worst "
                                             "run's simulate command replays it in the double reference)",)
    return real + (f"couplings {', '.join(f['couplings'])} within {f['coupling_tol']:.0%} of the true body's at t = "
            f"{f['check_at']:g} s: {100 * f['couplings_within']:.1f}% of runs; {f['replans']} re-plans, "
            f"{f['refused']} parameter vectors refused",
            f"slowest steps (CPU time): estimator {f['estimator_step_max_ns'] / 1e3:.1f} us, controller "
            f"{f['controller_step_max_ns'] / 1e3:.1f} us")

"""Each run's own yardstick: its minimum time to |x| <= tol on its true body (`rbsteer sweep --reference N`).

A campaign's settle times say little across bodies: on a body whose J12 is a twentieth of the
model's, no input steers x3 to rest in a minute. `reference_times` solves, for each of the first
N runs, the minimum-time problem of `rbsteer.mintime` on the run's true body, from its x(0), at
the campaign's torque bound, to the ball of the campaign's tolerance; `ratios` sets each run's
settle time against it. The solves are Dask tasks on the campaign's cluster (one `MinTimeSolver`
a worker process, built on its first task and reused), or run here when there is none.
"""

from __future__ import annotations

import math

import numpy as np

from design.errors import RbsteerError

__all__ = ["reference_times", "ratios", "summary", "format_reference"]

_SOLVERS: dict = {}
_BIG = np.finfo(float).max


def _one(plant, x0, body, tau_max, tol) -> float | None:
    """The minimum time of one run (None: none found, or x(0) already inside the ball)."""
    from .mintime import MinTimeSolver

    key = (plant.name, plant.param_names, tol)
    solver = _SOLVERS.get(key)
    if solver is None:
        solver = _SOLVERS[key] = MinTimeSolver(plant, radius=tol)
    try:
        return float(solver.solve(x0, tau_max, values=body).t_min)
    except RbsteerError:
        return None


def reference_times(plant, runs, tau_max: float, tol: float, client=None) -> list:
    """t_min of each run of ``runs`` (`rbsteer.campaign.Run`) on its body, in order; None where none exists."""
    if tau_max is None:
        raise RbsteerError("--reference needs a torque bound (--tau-max, or --world flight's 50 N m): the minimum "
                           "time of an unbounded input is 0")
    if client is None:
        return [_one(plant, r.x0, r.body, tau_max, tol) for r in runs]
    futures = [client.submit(_one, plant, r.x0, r.body, tau_max, tol, pure=False) for r in runs]
    return client.gather(futures)


def ratios(settle_times, t_min) -> np.ndarray:
    """settle / t_min per run: inf where the run did not settle, NaN where there is no reference."""
    out = []
    for s, t in zip(settle_times, t_min):
        if t is None or not t > 0:
            out.append(math.nan)
        else:
            out.append(math.inf if s is None else s / t)
    return np.array(out, float)


def summary(settle_times, t_min, t_final: float) -> dict:
    """The reference's figures for a report: how many runs, the ratios' median and 95th percentile (None, shown
    as inf, when more than that share did not settle), the runs unsettled, the t_min median and how many minimum
    times exceed the run's length ``t_final`` (no controller settles those)."""
    r = ratios(settle_times, t_min)
    have = r[~np.isnan(r)]
    finite = [t for t in t_min if t is not None]

    def q(v, p):
        if not v.size:
            return None
        # an unsettled run's ratio is inf; as the largest float, a quantile that falls on a finite ratio is that
        # ratio (numpy's interpolation towards inf itself gives NaN) and one beyond it is inf (None)
        x = float(np.quantile(np.where(np.isinf(v), _BIG, v), p))
        return x if x < _BIG / 2 else None

    return {"runs": len(r), "with_reference": int(have.size), "unsettled": int(np.sum(np.isinf(have))),
            "ratio_median": q(have, 0.5), "ratio_p95": q(have, 0.95),
            "t_min_median": float(np.median(finite)) if finite else None,
            "over_t_final": int(sum(t > t_final for t in finite))}


def format_reference(ref: dict, t_final: float) -> str:
    def v(x):
        return "inf" if x is None else f"{x:.3g}"

    return (f"  against each run's own minimum time on its true body ({ref['with_reference']} of {ref['runs']} "
            f"runs with one; t_min median {v(ref['t_min_median'])} s, {ref['over_t_final']} above the run's "
            f"{t_final:g} s): settle/t_min median {v(ref['ratio_median'])}, 95th percentile {v(ref['ratio_p95'])}; "
            f"{ref['unsettled']} did not settle")

"""`rbsteer simulate` of a composition (`design.composition.Composition`): its lines and its trajectory; the loop
itself is the Python reference harness/composed.c is checked against (`harness.composed_reference`)."""

from __future__ import annotations

import numpy as np

from harness.composed_reference import ComposedRun, check_values, simulate_composed

__all__ = ["ComposedRun", "check_values", "simulate_composed", "summary_composed", "trajectory_composed"]


def summary_composed(r: ComposedRun, c) -> list[str]:
    """`rbsteer simulate`'s lines for a composition: the end state, the estimates against the body, when it settled."""
    pl, est = c.plant, c.estimator
    names = ", ".join(f"{s.name} = {v:.6g} {s.unit}" for s, v in zip(pl.states, r.x[-1]))
    truth = pl.evaluate(dict(zip(pl.param_names, r.body)))
    q = est.estimated
    got = r.estimates[-1][pl.nx:pl.nx + len(q)]
    errs = ", ".join(f"{e.name} {100 * (g / float(e.value(truth)) - 1):+.3g}%" for e, g in zip(q, got))
    settled = "never (not by the end)" if r.settled_at is None else f"at t = {r.settled_at:g} s"
    return [f"{c.name}, estimator every {c.gyro_dt:g} s, controller every {c.controller_sample:g} s, t = "
            f"{r.t[-1]:g} s: {names}; peak |tau| = {float(np.abs(r.tau).max()):.6g}; {r.replans} re-plans",
            f"  estimates at the end against the true body: {errs}",
            f"  |x| < {r.tol:g} from then to the end: {settled}"]


def trajectory_composed(r: ComposedRun, c):
    """The run as a `rbsteer.simulate.Trajectory` (for --plot and --csv), at most 2,001 rows (the last kept): the
    true states, the estimated quantities in the place of a controller's state, the torque applied after each
    time (none after the last: NaN); no error variables, no V."""
    from .simulate import MAX_ROWS, Trajectory

    pl, est = c.plant, c.estimator
    n = len(r.t)
    rows = np.unique(np.r_[np.linspace(0, n - 1, min(n, MAX_ROWS)).round().astype(int), n - 1])
    q = est.estimated
    xi = np.vstack([r.estimates[:1], r.estimates])[:, pl.nx:pl.nx + len(q)]  # row 0: the estimate after the first
    tau = np.vstack([r.tau, np.full((1, pl.nu), np.nan)])
    units = {**{s.name: s.unit for s in pl.states}, **{i.name: i.unit for i in pl.inputs},
             **{e.name: e.unit for e in q}}
    return Trajectory(c.name, f"estimator every {c.gyro_dt:g} s, controller every {c.controller_sample:g} s",
                      r.t[rows], r.x[rows], xi[rows], np.zeros((len(rows), 0)), None, tau[rows],
                      tuple(e.name for e in q), (), units, pl.state_names, pl.input_names, pl.state_quantity,
                      pl.input_quantity, r.tol, r.settled_at)

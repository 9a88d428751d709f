"""`rbsteer simulate` and `rbsteer robustness` for an NMPC design: its real-time iteration on the plant.

The controller (design.rti, CasADi's virtual machine: the C's operations, which the
harness shows bit-identical in double) runs every dt; the plant is integrated by RK4
with 20 sub-steps per sample, the torque held and clipped by the actuator. The options
mean what they mean for a closed-form law: ``--inertia`` the controller's model (and
the body's), ``--body`` the true body, ``--tau-max`` the actuator's clip, ``--gains``
the controller's run-time parameters (its own bound is the gain ``tau_max``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from design.errors import RbsteerError
from design.rti import ClosedLoop, closed_loop, lower_nmpc

from .plots import _units
from .robustness import CASES, Row
from .simulate import MAX_SAMPLES, Trajectory, parse_gains

__all__ = ["NmpcRun", "check_run", "simulate_nmpc", "run_nmpc", "summary_nmpc", "trajectory_nmpc", "robustness_nmpc"]


@dataclass
class NmpcRun:
    run: ClosedLoop
    settled_at: float | None  # |x| < tol from then to the end
    tol: float
    dt: float
    arrived_at: float | None = None  # the design's own `design.settle.Settle` groups hold from then to the end


def simulate_nmpc(d, x0=None, plant_params=None, gains=None, t_final=None, dt=None, body=None, tau_max=None,
                  noise: float = 0.0, seed: int = 0, tol: float = 1e-3, lag: float = 0.0) -> NmpcRun:
    """One sampled closed loop of NMPC design ``d``; every value checked, one-line errors. ``lag``: the
    torque computed at a sample reaches the body this many seconds later (the previous one held till then)."""
    pl = d.plant
    plant_params = tuple(pl.check(plant_params if plant_params is not None else pl.numeric_values))
    body = tuple(pl.check(body)) if body is not None else plant_params
    t_final, dt = check_run(d, t_final, dt, tol, tau_max, noise, lag)
    x0 = tuple(x0) if x0 is not None else tuple(d.x0)
    if len(x0) != pl.nx:
        raise RbsteerError(f"--x0 needs {pl.nx} values ({', '.join(pl.state_names)})")
    g = dict(d.default_gains, **(gains or {}))
    p = list(plant_params) + [g[n] for n in d.gain_names]
    with np.errstate(all="ignore"):  # a state that overflows is a result (it does not settle), not a warning
        run = closed_loop(lower_nmpc(d), x0, t_final, dt=dt, params=p, true_params=body, tau_max=tau_max,
                          noise=noise, seed=seed, lag=lag)
    return NmpcRun(run, run.settle_time(tol, d.target_state), tol, dt, run.settle_time(d.settle, d.target_state))


def check_run(d, t_final, dt, tol, tau_max, noise, lag) -> tuple:
    """(t_final, dt) of a sampled run of NMPC design ``d`` (None: its own), every value checked in one line."""
    t_final = d.t_final if t_final is None else t_final
    dt = d.sample if dt is None else dt
    for name, v in (("--t-final", t_final), ("--dt", dt), ("--tol", tol)):
        if not (math.isfinite(v) and v > 0):
            raise RbsteerError(f"{name} must be > 0, got {v}")
    if dt > t_final:
        raise RbsteerError(f"--dt {dt:g} s is longer than --t-final {t_final:g} s")
    if not (math.isfinite(lag) and 0 <= lag < dt):
        raise RbsteerError(f"the actuators' lag ({lag:g} s: --delay gyro samples) must be shorter than the "
                           f"controller's sample ({dt:g} s)")
    if not t_final / dt <= MAX_SAMPLES:
        raise RbsteerError(f"--t-final {t_final:g} s at --dt {dt:g} s is {t_final / dt:.3g} samples; a sampled "
                           f"run takes at most {MAX_SAMPLES:,}")
    if tau_max is not None and not (math.isfinite(tau_max) and tau_max > 0):
        raise RbsteerError(f"--tau-max must be > 0, got {tau_max}")
    if not (math.isfinite(noise) and noise >= 0):
        raise RbsteerError(f"--noise must be >= 0, got {noise}")
    return float(t_final), float(dt)


def run_nmpc(d, x0=None, xi0=None, plant_params=None, gains=None, t_final=None, mode=None, dt=None, body=None,
             tau_max=None, noise=0.0, seed=0, tol=1e-3, delay=0, gyro_dt=None) -> NmpcRun:
    """`rbsteer simulate` of an NMPC design: sampled every ``dt`` (its own sample period by default), its
    torque reaching the body ``delay`` gyro samples (of ``gyro_dt``, else 1 ms) into the sample."""
    from .commands import DEFAULT_DT

    if mode == "continuous" or xi0:
        raise RbsteerError(f"design {d.name} is an NMPC controller: it runs sampled only (no --mode continuous) "
                           "and has no controller state (--xi0)")
    lag = delay * (DEFAULT_DT if gyro_dt is None else gyro_dt)
    return simulate_nmpc(d, x0=x0, plant_params=plant_params, gains=gains, t_final=t_final, dt=dt, body=body,
                         tau_max=tau_max, noise=noise, seed=seed, tol=tol, lag=lag)


def trajectory_nmpc(r: NmpcRun, d) -> Trajectory:
    """The run as a `rbsteer.simulate.Trajectory` (for --plot and --csv): the states at the samples, the
    torque applied over each sample (none after the last: NaN), no error variables and no V."""
    pl = d.plant
    n = len(r.run.t)
    tau = np.vstack([np.reshape(r.run.tau, (-1, pl.nu)), np.full((1, pl.nu), np.nan)])
    units = {**{s.name: s.unit for s in pl.states}, **{i.name: i.unit for i in pl.inputs}}
    x = np.asarray(r.run.x)
    off = x - np.asarray(d.target_state)  # the groups are measured from the set point
    panels, derived, at = [], [], 0
    for g in d.settle if len(d.settle) > 1 else ():  # a panel a group: the group's signal, else its states
        names = pl.state_names[at:at + g.size]
        if g.signal is not None:
            name, unit, of_norm = g.signal
            values = np.asarray(of_norm(np.linalg.norm(off[:, at:at + g.size], axis=1)), float)
            derived.append((name, unit, values))
            panels.append((name, unit, ((name, values),)))
        else:
            panels.append((g.quantity or pl.state_quantity, _units(units, names),
                           tuple((nm, x[:, at + i]) for i, nm in enumerate(names))))
        at += g.size
    return Trajectory(d.name, f"sampled every {r.dt:g} s", np.asarray(r.run.t), x, np.zeros((n, 0)),
                      np.zeros((n, 0)), None, tau, (), (), units, pl.state_names, pl.input_names, pl.state_quantity,
                      pl.input_quantity, r.tol, r.settled_at, tuple(panels), tuple(derived))



def summary_nmpc(r: NmpcRun, d) -> list[str]:
    """`rbsteer simulate`'s two lines for an NMPC run: the end state, the peak torque, the QPs; when it settled."""
    names = ", ".join(f"{s.name} = {v:.6g} {s.unit}" for s, v in zip(d.plant.states, r.run.x[-1]))
    def when(t):
        return "never (not by the end)" if t is None else f"at t = {t:g} s"

    lines = [f"{d.name}, sampled every {r.dt:g} s, t = {r.run.t[-1]:g} s: {names}; peak |tau| = "
             f"{float(abs(r.run.tau).max()):.6g}, {sum(r.run.taken)} QPs",
             f"  |x{'' if d.setpoint is None else ' - set point'}| < {r.tol:g} from then to the end: "
             f"{when(r.settled_at)}"]
    if len(d.settle) > 1:  # the design's own arrival, in the plant's words
        lines.append(f"  {' and '.join(g.text for g in d.settle)} from then to the end: {when(r.arrived_at)}")
    return lines


def robustness_nmpc(d, tau_max: float, t_final: float = 100.0, tol: float = 1e-3, cases=None) -> list[Row]:
    """`rbsteer.robustness.robustness`'s cases for an NMPC design: its own bound and the actuator's both tau_max."""
    nominal = d.plant.numeric_values
    gains = parse_gains(f"tau_max={tau_max!r}", d)
    rows = []
    for case in cases or CASES(len(nominal)):
        body = None if case.scale is None else tuple(v * s for v, s in zip(nominal, case.scale))
        r = simulate_nmpc(d, gains=gains, t_final=t_final, body=body, tau_max=tau_max, noise=case.noise, tol=tol)
        rows.append(Row(d.name, tau_max, case.name, r.settled_at, float(np.linalg.norm(r.run.x[-1]))))
    return rows

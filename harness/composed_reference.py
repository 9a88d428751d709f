"""The Python reference of a composition's loop (`design.composition.Composition`): what harness/composed.c must
reproduce, and what `rbsteer simulate` of a composition flies.

Every gyro sample k (t = k gyro_dt): the gyros give the true x plus Gaussian noise of ``noise``; the
estimator (`design.ekf.EkfReference`) takes it and the torque applied over the last gyro sample;
every ``every`` samples the controller (its kind's `reference`, the C's operations through CasADi)
takes the estimated x and the parameters the estimates stand for (kept at the last valid ones when
they break the controller's rules, as its C's params_set does), and is started cold first when
`design.composition.Composition.replans` says so. The noise is `harness.noise`'s stream
of ``seed``, the numbers harness/composed.c draws. Its torque, clipped per axis to
``tau_max``, reaches the body ``delay`` gyro samples later (zero before the first); the body, the true
plant ``body``, is advanced over each gyro sample by one RK4 step. Settled: the true |x| < tol from
some gyro sample to the end.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from design.errors import RbsteerError

__all__ = ["ComposedRun", "check_values", "simulate_composed"]


@dataclass
class ComposedRun:
    t: np.ndarray  # the gyro samples' times, then the end
    x: np.ndarray  # the true state at each
    estimates: np.ndarray  # the estimator's outputs after each gyro sample (x, the quantities, their variances)
    tau: np.ndarray  # the torque applied over each gyro sample
    replans: int  # cold starts of the controller for a change of sign
    refused: int  # controller samples whose mapped parameters broke its rules (the last valid ones kept)
    settled_at: float | None
    tol: float
    body: tuple


def _settle(t, x, tol):
    norms = np.linalg.norm(x, axis=1)
    above = np.flatnonzero(~(norms < tol))
    if not above.size:
        return 0.0
    return None if above[-1] == len(norms) - 1 else float(t[above[-1] + 1])


def check_values(c, t_final, tol, tau_max, noise, delay) -> float:
    """The run's length of composition ``c`` (None: its controller's), every value checked in one line."""
    t_final = c.t_final if t_final is None else t_final
    for name, v in (("--t-final", t_final), ("--tol", tol)):
        if not (math.isfinite(v) and v > 0):
            raise RbsteerError(f"{name} must be > 0, got {v}")
    if tau_max is not None and not (math.isfinite(tau_max) and tau_max > 0):
        raise RbsteerError(f"--tau-max must be > 0, got {tau_max}")
    if not (math.isfinite(noise) and noise >= 0):
        raise RbsteerError(f"--noise must be >= 0, got {noise}")
    if int(delay) != delay or not 0 <= delay <= 1000:
        raise RbsteerError(f"--delay must be a whole number of gyro samples in 0..1000, got {delay}")
    return float(t_final)


def simulate_composed(c, controller, x0=None, t_final=None, body=None, tau_max=None, noise: float = 0.0,
                      seed: int = 0, tol: float = 1e-3, delay: int = 0) -> ComposedRun:
    """One closed loop of composition ``c`` whose controller's sample is ``controller`` (its kind's
    `harness.kinds.KindHarness.reference`); every value checked, one-line errors."""
    from design.ekf import EkfReference, lower_ekf
    from design.integrate import plant_rk4

    from .noise import gaussian_stream

    pl = c.plant
    t_final = check_values(c, t_final, tol, tau_max, noise, delay)
    x0 = np.asarray(c.x0 if x0 is None else x0, float)
    if x0.shape != (pl.nx,):
        raise RbsteerError(f"--x0 needs {pl.nx} values ({', '.join(pl.state_names)})")
    body = tuple(pl.check(body if body is not None else pl.numeric_values))
    est, ctrl = c.estimator, c.controller
    estimator = EkfReference(lower_ekf(est))
    pe = np.asarray(est.vector_defaults, float)
    pc = c.controller_defaults(tau_max)
    F = plant_rk4(pl, 1)
    g = gaussian_stream(seed)
    n, gdt, nx, names = int(round(t_final / c.gyro_dt)), c.gyro_dt, pl.nx, est.estimated_names
    es, cs = estimator.init(), controller.init()
    pending = deque([np.zeros(pl.nu)] * delay)
    applied, command = np.zeros(pl.nu), np.zeros(pl.nu)
    then, replans, refused, p_last = None, 0, 0, pc
    x = x0
    xs, outs, taus = [x], [], []
    for k in range(n):
        y = x + noise * np.array([next(g) for _ in range(nx)]) if noise > 0 else x
        out, es = estimator.step(es, y, applied, pe, gdt)
        outs.append(out)
        if k % c.every == 0:
            e = dict(zip(names, out[nx:nx + len(names)]))
            now = tuple(float(e[q]) for q in c.replan_on)
            if c.replans(now, then):
                cs, replans, then = controller.init(), replans + 1, now
            then = now if then is None else then
            p = c.controller_vector(e, out[:nx], pc)
            if ctrl.vector_valid(p):
                p_last = p
            else:  # the C's params_set refuses it and keeps the last it accepted
                refused += 1
            command, cs = controller.step(cs, out[:nx], p_last, c.controller_sample)
            if tau_max is not None:
                command = np.clip(command, -tau_max, tau_max)
        pending.append(command)
        applied = pending.popleft()
        with np.errstate(all="ignore"):
            x = np.asarray(F(x, applied, body, gdt)).ravel()
        xs.append(x)
        taus.append(applied)
    t = gdt * np.arange(n + 1)
    xs = np.array(xs)
    return ComposedRun(t, xs, np.array(outs), np.array(taus), replans, refused, _settle(t, xs, tol), tol, body)

"""The sampled loop: the law run every dt with its input held, as the generated C runs it; numerical.

At each sample the law's command u(x_k, xi_k) is held for dt; the controller
states advance by one RK4 step with x held (the generated ``step``); the plant
is integrated over dt with u held by RK4 substeps of at most `SUBSTEP` s. For a
set of starts, at the plant's values and the default gains, two largest dt are
searched, each by a descending geometric scan from `DT_MAX` (factor `FACTOR`,
down to `DT_MIN`; none passing gives 0) to the first dt that passes, then bisection between it and the failing dt above
it (to `REL_TOL`):

- *V decreases*: V(k+1) <= V(k) + `V_TOL` V(0) at every sample over the horizon;
- *converges* (stays bounded and settles): every sample finite, every |x_i| <=
  `BOUNDED` max |x_i(0)|, and V(end) <= `CONVERGED` V(0) (not smaller: the
  adaptive V keeps the parameter errors, which need not vanish).

A dt found this way passes, and the dt just above it (relative `REL_TOL`)
fails; smaller dt are not all simulated (a loop could fail below and pass above).
CasADi builds and runs the simulation (a function map over starts, accumulated
over samples), so each run costs milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Params

__all__ = ["CONVERGED", "DT_MAX", "SampledBounds", "sampled_bounds", "starts"]

DT_MAX, DT_MIN, FACTOR, REL_TOL = 8.0, 1e-3, 1.6, 0.03
SUBSTEP = 0.02  # s, the plant's RK4 substep inside one sample
MIN_SAMPLES = 10  # a run is the horizon or this many samples, whichever is longer
V_TOL = 1e-9  # V may rise by this fraction of V(0) between samples (rounding)
CONVERGED = 0.5  # V(end) <= CONVERGED V(0): V settles (the adaptive V keeps its parameter errors)
BOUNDED = 10.0  # |x_i| <= BOUNDED max|x_i(0)| at every sample


@dataclass
class SampledBounds:
    """The largest dt (s) found for V decrease and for convergence, and how they were found."""

    dt_decrease: float | None
    dt_converge: float
    horizon: float
    starts: tuple
    runs: int


def starts(design) -> tuple:
    """The stated starts: the design's x0 and its sign flips on the first and last state (xi at xi0)."""
    x0 = tuple(float(v) for v in design.x0)
    flips = [x0]
    if len(x0) > 1:
        flips.append((-x0[0],) + x0[1:-1] + (-x0[-1],))
        flips.append(x0[:-1] + (-x0[-1],))
    return tuple(dict.fromkeys(flips))


def _rk4(f, z, h):
    k1 = f(z)
    k2 = f(z + h / 2 * k1)
    k3 = f(z + h / 2 * k2)
    k4 = f(z + h * k3)
    return z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _parts(design):
    """CasADi Functions, built once per design: (u, V) of the state, the plant's substep, the xi rate."""
    import casadi as ca

    pl = design.plant
    every = dict(pl.evaluate(pl.numeric_values))
    every.update(design.default_gains)
    law = Params({n: every[n] for n in design.law_params + design.gain_names}, "sampled loop")
    allp = Params(every, "sampled loop")
    nx, nxi = pl.nx, len(design.xi_names)
    s = ca.SX.sym("s", nx + nxi)
    x, xi = [s[i] for i in range(nx)], [s[nx + i] for i in range(nxi)]
    u = ca.SX.sym("u", pl.nu)
    h = ca.SX.sym("h")
    law_out = ca.Function("law", [s], [ca.vertcat(*design.control(x, xi, law)),
                                       design.V(list(design.errors(x, xi, allp)), allp)])
    X = ca.SX.sym("X", nx)

    def plant_rate(z):
        return ca.vertcat(*pl.dynamics([z[i] for i in range(nx)], [u[k] for k in range(pl.nu)], allp))

    sub = ca.Function("sub", [X, u, h], [_rk4(plant_rate, X, h)])
    if nxi:
        def xi_rate(z):
            return ca.vertcat(*design.update(x, [z[i] for i in range(nxi)], law))

        xi_step = ca.Function("xi_step", [s, h], [_rk4(xi_rate, ca.vertcat(*xi), h)])
    else:
        xi_step = None
    return law_out, sub, xi_step


def _simulator(design, parts, dt, n_samples, n_starts):
    import casadi as ca

    law_out, sub, xi_step = parts
    nx = design.plant.nx
    n_sub = max(1, math.ceil(dt / SUBSTEP))
    s = ca.MX.sym("s", nx + len(design.xi_names))
    u, V = law_out(s)
    acc = sub.mapaccum("hold", n_sub, [0], [0])
    X_path = acc(s[:nx], ca.repmat(u, 1, n_sub), ca.DM.ones(1, n_sub) * (dt / n_sub))
    X_next = X_path[:, -1]
    nxt = ca.vertcat(X_next, xi_step(s, dt)) if xi_step is not None else X_next
    step = ca.Function("step", [s], [nxt, V])
    return step.map(n_starts).mapaccum("sim", n_samples)


def _run(design, parts, dt, horizon, s0):
    n = max(MIN_SAMPLES, math.ceil(horizon / dt))
    sim = _simulator(design, parts, dt, n, s0.shape[1])
    states, Vs = sim(s0)
    states, Vs = np.array(states), np.array(Vs).reshape(n, s0.shape[1])
    return Vs, states[:design.plant.nx]


def _passes(design, parts, dt, horizon, s0):
    """(V decreases at every sample, converges: bounded and V(end) <= `CONVERGED` V(0))."""
    Vs, xs = _run(design, parts, dt, horizon, s0)
    V0 = Vs[0]
    if not (np.all(np.isfinite(Vs)) and np.all(np.isfinite(xs))):
        return False, False
    decrease = bool(np.all(np.diff(Vs, axis=0) <= V_TOL * V0))
    bounded = np.max(np.abs(xs)) <= BOUNDED * np.max(np.abs(s0[:design.plant.nx]))
    return decrease, bool(bounded and np.all(Vs[-1] <= CONVERGED * V0))


def _largest(test, counter):
    dt_fail, dt = None, DT_MAX
    while dt >= DT_MIN:
        counter[0] += 1
        if test(dt):
            break
        dt_fail, dt = dt, dt / FACTOR
    else:
        return 0.0
    if dt_fail is None:
        return dt
    lo, hi = dt, dt_fail
    while hi / lo > 1 + REL_TOL:
        mid = math.sqrt(lo * hi)
        counter[0] += 1
        lo, hi = (mid, hi) if test(mid) else (lo, mid)
    return lo


def sampled_bounds(design, decrease=True) -> SampledBounds:
    """The largest dt for V decrease and for convergence over the design's t_final, from `starts`.

    ``decrease=False`` skips the V-decrease search (dt_decrease is then None): for a design whose
    continuous V-dot is not nonpositive, V need not decrease at any dt.
    """
    st = starts(design)
    s0 = np.array([list(x) + [float(v) for v in design.xi0] for x in st]).T
    horizon = float(design.t_final)
    counter = [0]
    cache = {}
    parts = _parts(design)

    def result(dt):
        if dt not in cache:
            cache[dt] = _passes(design, parts, dt, horizon, s0)
        return cache[dt]

    dt_dec = _largest(lambda dt: result(dt)[0], counter) if decrease else None
    dt_conv = _largest(lambda dt: result(dt)[1], counter)
    return SampledBounds(dt_dec, dt_conv, horizon, st, len(cache))

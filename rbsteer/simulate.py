"""Closed-loop simulation: continuous (CVODES) or sampled through the `step` Function exported to C.

- ``continuous``: plant and controller states integrated together by CasADi's
  CVODES integrator, abstol 1e-12, reltol 1e-10, output on a uniform grid.
- ``sampled``: the controller runs every dt through `codegen.lowering.lower(...).step`
  (the Function the C is generated from); between samples the plant is
  integrated by RK4 with 4 sub-steps, the torque held (`codegen.sampled`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from codegen.lowering import control_tau, lower, update
from codegen.sampled import clip, delayed_sample_function, sample_function
from design.checks.lyapunov import identity
from design.errors import DesignError, RbsteerError
from design.spec import Params
from design.symbolic import closed_loop

__all__ = ["Setup", "Trajectory", "run_closed_form", "summary",
           "make_setup", "with_true_plant", "settle_time", "parse_vector", "parse_gains",
           "simulate", "write_csv", "read_csv", "MAX_ROWS", "MAX_SAMPLES", "CVODES_OPTIONS"]

#: Output rows at most (sampled runs are decimated to this many samples).
MAX_ROWS = 2001
#: Samples of one sampled run at most (--t-final / --dt): a run keeps every sample while it runs
#: (about 3 kB each), so this bounds its memory (about 1.5 GB) and time.
MAX_SAMPLES = 500_000
#: CVODES reports its failures as the exception rbsteer turns into one line; its warnings
#: printed on the way (an Inf in the right-hand side, ...) would be more lines.
CVODES_OPTIONS = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 1_000_000,
                  "show_eval_warnings": False, "disable_internal_warnings": True}
MODES = ("continuous", "sampled")


@dataclass(frozen=True)
class Setup:
    design: object
    x0: tuple
    xi0: tuple
    plant_params: tuple  # the controller's plant parameters (the rigid body's inertia); also the body's by default
    gains: dict
    t_final: float
    mode: str = "continuous"
    dt: float = 1e-3
    substeps: int = 4
    body: tuple | None = None  # the true plant's parameters, when they differ from the controller's
    tau_max: float | None = None  # every physical input clipped to |tau| <= tau_max (else the plant's bounds)
    noise: float = 0.0  # standard deviation of Gaussian noise on the measured x (sampled mode)
    seed: int = 0  # of that noise
    delay: int = 0  # the controller measures x this many whole samples late (sampled mode)
    tol: float = 1e-3  # settled once |x| stays below tol to the end

    @property
    def true_params(self) -> tuple:
        """The parameters of the body that is simulated."""
        return self.body if self.body is not None else self.plant_params

    @property
    def bound(self) -> tuple | None:
        """Per physical input, the actuator's limit (None: unlimited); None when no input is limited."""
        pl = self.design.plant
        b = tuple(self.tau_max if self.tau_max is not None else i.bound for i in pl.inputs)
        return None if all(v is None for v in b) else b

    @property
    def pvec(self) -> list:
        """The controller's parameter vector: the plant's parameters, then gains in the design's order."""
        return list(self.plant_params) + [self.gains[g.name] for g in self.design.gains]

    @property
    def params(self) -> Params:
        """Every parameter by name, numeric: the plant's, its derived quantities, gains."""
        values = dict(self.design.plant.evaluate(self.plant_params))
        values.update(self.gains)
        return Params(values, f"design {self.design.name!r}")


@dataclass
class Trajectory:
    design: str
    mode: str
    t: np.ndarray
    x: np.ndarray  # (N, nx)
    xi: np.ndarray  # (N, nxi)
    e: np.ndarray  # (N, n_errors)
    V: np.ndarray | None  # (N,); None for a controller without a Lyapunov function (an NMPC design)
    tau: np.ndarray  # (N, nu)
    xi_names: tuple = ()
    error_names: tuple = ()
    units: dict = field(default_factory=dict)
    state_names: tuple = ()
    input_names: tuple = ()
    state_quantity: str = "state"
    input_quantity: str = "input"
    tol: float = 1e-3
    settled_at: float | None = None  # the time from which |x| < tol to the end; None: never settled
    #: the plot's state panels, each (quantity, unit, ((label, values), ...)); empty: one panel of every state
    state_panels: tuple = ()
    #: signals computed from the states, each (name, unit, values): written to the CSV after the states
    derived: tuple = ()

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """Every signal with a header naming its unit."""
        u = self.units
        cols = [("t [s]", self.t)]
        cols += [(f"{n} [{u[n]}]", self.x[:, i]) for i, n in enumerate(self.state_names)]
        cols += [(f"{n} [{unit}]", v) for n, unit, v in self.derived]
        cols += [(f"{n} [{u[n]}]", self.xi[:, i]) for i, n in enumerate(self.xi_names)]
        cols += [(f"e:{n} [{u['e:' + n]}]", self.e[:, i]) for i, n in enumerate(self.error_names)]
        cols += [(f"V [{u['V']}]", self.V)] if self.V is not None else []
        cols += [(f"{n} [{u[n]}]", self.tau[:, i]) for i, n in enumerate(self.input_names)]
        return cols


def parse_vector(text: str | None, n: int, what: str) -> tuple | None:
    """'a,b,c' -> floats, exactly n of them, all finite; None passes through."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")] if text.strip() else []
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise RbsteerError(f"{what} {text!r} is not a comma-separated list of numbers") from None
    if len(values) != n:
        raise RbsteerError(f"{what} needs {n} numbers, got {len(values)} in {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise RbsteerError(f"{what} {text!r} has a value that is not finite")
    return values


def parse_gains(text: str | None, design) -> dict:
    """'k=2,c1=0.5' -> {name: value} over the design's gains, names and signs checked."""
    gains = dict(design.default_gains)
    if not text:
        return gains
    known = {g.name: g for g in design.gains}
    given = set()
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise RbsteerError(f"--gains item {item!r} is not name=value")
        if name in given:
            raise RbsteerError(f"--gains gives {name} twice in {text!r}")
        given.add(name)
        if name not in known:
            raise RbsteerError(f"unknown gain {name!r} for design {design.name} "
                               f"(its gains: {', '.join(known) or 'none'})")
        try:
            v = float(value)
        except ValueError:
            raise RbsteerError(f"gain {name} = {value!r} is not a number") from None
        if not math.isfinite(v) or (known[name].positive and not v > 0):
            raise RbsteerError(f"gain {name} = {value} must be finite" + (" and > 0" if known[name].positive else ""))
        gains[name] = v
    return gains


def make_setup(design, x0=None, xi0=None, plant_params=None, gains=None, t_final=None, mode="continuous",
               dt=1e-3) -> Setup:
    """A validated simulation setup; defaults from the design and its plant (its values or defaults)."""
    if mode not in MODES:
        raise RbsteerError(f"unknown mode {mode!r} (choose from {', '.join(MODES)})")
    pl = design.plant
    plant_params = tuple(pl.check(plant_params if plant_params is not None else pl.numeric_values))
    t_final = design.t_final if t_final is None else t_final
    if not (math.isfinite(t_final) and t_final > 0):
        raise RbsteerError(f"--t-final must be > 0 s, got {t_final}")
    if not (math.isfinite(dt) and dt > 0):
        raise RbsteerError(f"--dt must be > 0 s, got {dt}")
    if mode == "sampled" and dt > t_final:
        raise RbsteerError(f"--dt {dt} s is longer than --t-final {t_final} s")
    if mode == "sampled" and not t_final / dt <= MAX_SAMPLES:  # also an overflow to inf
        raise RbsteerError(f"--t-final {t_final:g} s at --dt {dt:g} s is {t_final / dt:.3g} samples; a sampled "
                           f"run takes at most {MAX_SAMPLES:,} (raise --dt or lower --t-final)")
    x0 = tuple(x0) if x0 is not None else tuple(design.x0)
    if len(x0) != pl.nx:
        raise RbsteerError(f"--x0 needs {pl.nx} values ({', '.join(pl.state_names)})")
    xi0 = tuple(xi0) if xi0 is not None else tuple(design.xi0)
    if len(xi0) != len(design.xi_names):
        raise RbsteerError(f"--xi0 needs {len(design.xi_names)} values ({', '.join(design.xi_names) or 'none'})")
    setup = Setup(design, x0, xi0, plant_params, dict(gains if gains is not None else design.default_gains),
                  float(t_final), mode, float(dt))
    _check_domain(setup)
    if mode == "sampled":
        _check_sampling(setup)
    return setup


def _check_sampling(setup: Setup) -> None:
    """Refuse a dt the generated step refuses: one that breaks a sampling rule (`design.checks.dt_rules`)."""
    d = setup.design
    values = dict(zip(d.plant.param_names, setup.plant_params), **setup.gains)
    for rule in d.sampling_rules():
        if not rule.holds(values, setup.dt):
            fix = f"lower --dt, or change {', '.join(rule.names)}" if rule.names else "lower --dt"
            raise RbsteerError(f"design {d.name}: {rule.violation(values, setup.dt, what='--dt')}; the generated "
                               f"step refuses it (RBSTEER_ERR_DT): {fix}")


def with_true_plant(setup: Setup, body=None, tau_max=None, noise: float = 0.0, seed: int = 0,
                    tol: float = 1e-3, delay: int = 0) -> Setup:
    """``setup`` with the world made less ideal: a true body apart from the controller's parameters,
    the torque clipped per axis to ``tau_max``, Gaussian noise of std ``noise`` (seeded by ``seed``) on
    the measured x, the measurement ``delay`` whole samples old."""
    pl = setup.design.plant
    body = tuple(pl.check(body)) if body is not None else None
    if tau_max is not None and not (math.isfinite(tau_max) and tau_max > 0):
        raise RbsteerError(f"--tau-max must be > 0, got {tau_max}")
    if not (math.isfinite(noise) and noise >= 0):
        raise RbsteerError(f"--noise must be >= 0, got {noise}")
    if noise > 0 and setup.mode != "sampled":
        raise RbsteerError("--noise needs --mode sampled (the controller measures x at each sample)")
    if not (math.isfinite(tol) and tol > 0):
        raise RbsteerError(f"--tol must be > 0, got {tol}")
    if int(delay) != delay or delay < 0:
        raise RbsteerError(f"--delay must be a whole number of samples >= 0, got {delay}")
    if delay and setup.mode != "sampled":
        raise RbsteerError("--delay needs --mode sampled (it counts samples)")
    return dataclasses.replace(setup, body=body, tau_max=None if tau_max is None else float(tau_max),
                               noise=float(noise), seed=int(seed), tol=float(tol), delay=int(delay))


def settle_time(t, norms, tol) -> float | None:
    """The first time from which ``norms`` stays below ``tol`` to the end; None if the last is not."""
    above = np.flatnonzero(np.asarray(norms) >= tol)
    if not above.size:
        return float(t[0])
    last = int(above[-1])
    return None if last == len(norms) - 1 else float(t[last + 1])


def _check_domain(setup: Setup) -> None:
    """Refuse plant parameters where the design's law is undefined (its V-dot identity's conditions)."""
    cl = closed_loop(setup.design)
    values = {cl.s.params[n]: v for n, v in setup.params.items() if n in cl.s.params}
    given = ", ".join(f"{n} = {v:g}" for n, v in zip(setup.design.plant.param_names, setup.plant_params))
    for cond in identity(cl).conditions:
        if cond.xreplace(values) == 0:
            raise DesignError(f"design {setup.design.name} needs {cond} != 0, and these plant parameters "
                              f"({given}) make it 0")


def _signals(setup: Setup) -> ca.Function:
    d = setup.design
    nx = d.plant.nx
    x, xi = ca.SX.sym("x", nx), ca.SX.sym("xi", len(d.xi_names))
    xs, xis = [x[i] for i in range(nx)], [xi[i] for i in range(xi.numel())]
    p = setup.params
    e = list(d.errors(xs, xis, p))
    V = d.V(e, p)
    _, tau = control_tau(d, xs, xis, setup.pvec)
    return ca.Function("signals", [x, xi], [ca.vertcat(*e), V, clip(ca.vertcat(*tau), setup.bound)])


def _units(d) -> dict:
    pl = d.plant
    out = {s.name: s.unit for s in pl.states}
    out.update({i.name: i.unit for i in pl.inputs})
    out.update({n: d.unit(n) for n in d.xi_names})
    out.update({f"e:{n}": d.unit(n) for n in d.error_names})
    out["V"] = d.unit("V")
    return out


def _finish(setup: Setup, t, X, XI, tau=None, settled_at=None) -> Trajectory:
    """The signals at the output times; ``tau`` the applied inputs of the first rows, where known (the
    rest: the law at the state, clipped)."""
    d = setup.design
    pl = d.plant
    n = len(t)
    sig = _signals(setup).map(n)
    E, V, TAU = sig(X.T, XI.T if XI.size else np.zeros((0, n)))
    tau = TAU.full().T if tau is None else np.vstack([np.reshape(tau, (-1, pl.nu)), TAU.full().T[len(tau):]])
    return Trajectory(d.name, setup.mode, np.asarray(t), X, XI.reshape(n, len(d.xi_names)), E.full().T,
                      V.full().ravel(), tau, tuple(d.xi_names), tuple(d.error_names), _units(d),
                      pl.state_names, pl.input_names, pl.state_quantity, pl.input_quantity, setup.tol, settled_at)


def _continuous(setup: Setup) -> Trajectory:
    d = setup.design
    pl = d.plant
    nx, nxi = pl.nx, len(d.xi_names)
    S = ca.SX.sym("s", nx + nxi)
    x, xi = [S[i] for i in range(nx)], [S[nx + i] for i in range(nxi)]
    _, tau = control_tau(d, x, xi, setup.pvec)
    tau = clip(ca.vertcat(*tau), setup.bound)
    tau = [tau[k] for k in range(pl.nu)]
    base = dict(zip(pl.param_names, setup.true_params))
    xdot = pl.dynamics(x, pl.normalised(tau, base), pl.evaluate(base))
    ode = ca.vertcat(*xdot, *update(d, x, xi, setup.pvec))
    grid = np.linspace(0.0, setup.t_final, MAX_ROWS)
    F = ca.integrator("closed_loop", "cvodes", {"x": S, "ode": ode}, 0.0, list(grid[1:]), CVODES_OPTIONS)
    s0 = np.array(setup.x0 + setup.xi0, float)
    try:
        out = F(x0=s0)["xf"].full()
    except RuntimeError as exc:
        raise RbsteerError(f"CVODES failed on this run: {str(exc).splitlines()[-1]}") from None
    states = np.vstack([s0, out.T])
    settled = settle_time(grid, np.linalg.norm(states[:, :nx], axis=1), setup.tol)
    return _finish(setup, grid, states[:, :nx], states[:, nx:], settled_at=settled)


def _sampled(setup: Setup) -> Trajectory:
    low = lower(setup.design)
    nx = setup.design.plant.nx
    steps = int(round(setup.t_final / setup.dt))
    noisy = setup.noise > 0
    n = steps
    args = [np.array(setup.x0, float), np.array(setup.xi0, float),
            np.tile(np.array(setup.pvec, float)[:, None], (1, n)),
            np.tile(np.array(setup.true_params, float)[:, None], (1, n)), np.full((1, n), setup.dt)]
    noise = np.random.default_rng(setup.seed).normal(0.0, setup.noise, size=(nx, n)) if noisy else None
    if setup.delay:
        acc = delayed_sample_function(low, setup.substeps, setup.bound, setup.delay).mapaccum(
            "run", steps, [0, 1, 2], [0, 1, 2])
        buf = np.tile(np.array(setup.x0, float), setup.delay)  # before the first sample, x(0) was measured
        args = args[:2] + [buf] + args[2:] + [noise if noisy else np.zeros((nx, n))]
        X, XI, _, TAU = acc(*args)
    else:
        acc = sample_function(low, setup.substeps, setup.bound, noisy).mapaccum("run", steps, [0, 1], [0, 1])
        if noisy:  # one seed: the same run every time
            args.append(noise)
        X, XI, TAU = acc(*args)
    xs = np.hstack([np.array(setup.x0, float)[:, None], X.full()]).T
    xis = np.hstack([np.array(setup.xi0, float)[:, None], XI.full()]).T if low.nxi else np.zeros((n + 1, 0))
    taus = TAU.full().T  # the torque applied over each sample (the final state's is the law's, in _finish)
    stride = max(1, int(math.ceil((n + 1) / MAX_ROWS)))
    keep = np.unique(np.append(np.arange(0, n + 1, stride), n))  # always the final sample
    settled = settle_time(np.arange(n + 1) * setup.dt, np.linalg.norm(xs, axis=1), setup.tol)
    return _finish(setup, keep * setup.dt, xs[keep], xis[keep], taus[keep[:-1]], settled)


def simulate(setup: Setup) -> Trajectory:
    """Run ``setup``; the torques reported are the control law at each output time (in sampled
    mode, the torque applied over the following sample)."""
    traj = _continuous(setup) if setup.mode == "continuous" else _sampled(setup)
    if not np.all(np.isfinite(traj.x)):
        raise RbsteerError(f"the {setup.mode} run of {setup.design.name} diverged (non-finite state)")
    return traj


def write_csv(traj: Trajectory, path) -> None:
    """Every signal of ``traj`` to ``path``, written whole or not at all (`codegen.atomic`)."""
    from codegen.atomic import write_with

    cols = traj.columns()

    def write(tmp):
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([h for h, _ in cols])
            for row in zip(*[c for _, c in cols]):
                w.writerow([repr(float(v)) for v in row])

    write_with(path, write)


def read_csv(path) -> tuple[list, np.ndarray]:
    """(headers, data) of a CSV written by `write_csv`."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def run_closed_form(design, x0=None, xi0=None, plant_params=None, gains=None, t_final=None, mode=None, dt=None,
                    body=None, tau_max=None, noise=0.0, seed=0, tol=1e-3, delay=0, gyro_dt=None) -> Trajectory:
    """`rbsteer simulate` of a closed-form design: continuous by default, sampled every ``dt`` (the
    gyros' period ``gyro_dt`` of the world, else `rbsteer.commands.DEFAULT_DT`), ``delay`` samples late."""
    from .commands import DEFAULT_DT

    dt = dt if dt is not None else gyro_dt if gyro_dt is not None else DEFAULT_DT
    setup = make_setup(design, x0=x0, xi0=xi0, plant_params=plant_params, gains=gains, t_final=t_final,
                       mode=mode or "continuous", dt=dt)
    return simulate(with_true_plant(setup, body=body, tau_max=tau_max, noise=noise, seed=seed, tol=tol,
                                    delay=delay))


def summary(traj: Trajectory, plant) -> list[str]:
    """`rbsteer simulate`'s two lines: the end state with units and V, and when |x| settled below tol."""
    names = ", ".join(f"{s.name} = {v:.6g} {s.unit}" for s, v in zip(plant.states, traj.x[-1]))
    settled = "never (not by the end)" if traj.settled_at is None else f"at t = {traj.settled_at:g} s"
    return [f"{traj.design}, {traj.mode}, t = {traj.t[-1]:g} s: {names}; V = {traj.V[-1]:.6g} (from {traj.V[0]:.6g})",
            f"  |x| < {traj.tol:g} from then to the end: {settled}"]

"""Closed-loop simulation: continuous (CVODES) or sampled through the `step` Function exported to C.

- ``continuous``: plant and controller states integrated together by CasADi's
  CVODES integrator, abstol 1e-12, reltol 1e-10, output on a uniform grid.
- ``sampled``: the controller runs every dt through `codegen.lowering.lower(...).step`
  (the Function the C is generated from); between samples the plant is
  integrated by RK4 with 4 sub-steps, the torque held (`codegen.sampled`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from codegen.lowering import control_tau, lower, update
from codegen.sampled import sample_function
from design.checks.lyapunov import identity
from design.errors import DesignError, RbsteerError
from design.plant import COUPLING_NAMES, DEFAULT_INERTIA, coupling, dynamics, validate_inertia
from design.spec import Params
from design.symbolic import closed_loop

__all__ = ["Setup", "Trajectory", "make_setup", "parse_vector", "parse_gains", "simulate", "write_csv",
           "read_csv", "MAX_ROWS", "CVODES_OPTIONS"]

#: Output rows at most (sampled runs are decimated to this many samples).
MAX_ROWS = 2001
CVODES_OPTIONS = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 1_000_000}
MODES = ("continuous", "sampled")


@dataclass(frozen=True)
class Setup:
    design: object
    x0: tuple
    xi0: tuple
    inertia: tuple
    gains: dict
    t_final: float
    mode: str = "continuous"
    dt: float = 1e-3
    substeps: int = 4

    @property
    def pvec(self) -> list:
        """The controller's parameter vector: inertia, then gains in the design's order."""
        return list(self.inertia) + [self.gains[g.name] for g in self.design.gains]

    @property
    def params(self) -> Params:
        """Every parameter by name, numeric: inertia, couplings, gains."""
        values = dict(zip(("j1", "j2", "j3"), self.inertia))
        values.update(zip(COUPLING_NAMES, coupling(*self.inertia)))
        values.update(self.gains)
        return Params(values, f"design {self.design.name!r}")


@dataclass
class Trajectory:
    design: str
    mode: str
    t: np.ndarray
    x: np.ndarray  # (N, 3)
    xi: np.ndarray  # (N, nxi)
    e: np.ndarray  # (N, n_errors)
    V: np.ndarray  # (N,)
    tau: np.ndarray  # (N, 2)
    xi_names: tuple = ()
    error_names: tuple = ()
    units: dict = field(default_factory=dict)

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """Every signal with a header naming its unit."""
        cols = [("t [s]", self.t)]
        cols += [(f"x{i + 1} [rad/s]", self.x[:, i]) for i in range(3)]
        cols += [(f"{n} [{self.units.get(n, 'rad/s')}]", self.xi[:, i]) for i, n in enumerate(self.xi_names)]
        cols += [(f"e:{n} [{self.units.get(n, 'rad/s')}]", self.e[:, i]) for i, n in enumerate(self.error_names)]
        cols += [("V [(rad/s)^2]", self.V), ("tau1 [N m]", self.tau[:, 0]), ("tau2 [N m]", self.tau[:, 1])]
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
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise RbsteerError(f"--gains item {item!r} is not name=value")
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


def make_setup(design, x0=None, xi0=None, inertia=None, gains=None, t_final=None, mode="continuous",
               dt=1e-3) -> Setup:
    """A validated simulation setup; defaults from the design (and the default inertia)."""
    if mode not in MODES:
        raise RbsteerError(f"unknown mode {mode!r} (choose from {', '.join(MODES)})")
    inertia = tuple(validate_inertia(*(inertia or design.plant.inertia or DEFAULT_INERTIA)))
    t_final = design.t_final if t_final is None else t_final
    if not (math.isfinite(t_final) and t_final > 0):
        raise RbsteerError(f"--t-final must be > 0 s, got {t_final}")
    if not (math.isfinite(dt) and dt > 0):
        raise RbsteerError(f"--dt must be > 0 s, got {dt}")
    if mode == "sampled" and dt > t_final:
        raise RbsteerError(f"--dt {dt} s is longer than --t-final {t_final} s")
    x0 = tuple(x0) if x0 is not None else tuple(design.x0)
    xi0 = tuple(xi0) if xi0 is not None else tuple(design.xi0)
    if len(xi0) != len(design.xi_names):
        raise RbsteerError(f"--xi0 needs {len(design.xi_names)} values ({', '.join(design.xi_names) or 'none'})")
    setup = Setup(design, x0, xi0, inertia, dict(gains if gains is not None else design.default_gains),
                  float(t_final), mode, float(dt))
    _check_domain(setup)
    return setup


def _check_domain(setup: Setup) -> None:
    """Refuse a body where the design's law is undefined (its V-dot identity's conditions)."""
    cl = closed_loop(setup.design)
    values = {cl.s.params[n]: v for n, v in setup.params.items() if n in cl.s.params}
    for cond in identity(cl).conditions:
        if cond.xreplace(values) == 0:
            raise DesignError(f"design {setup.design.name} needs {cond} != 0, and this body "
                              f"(inertia {setup.inertia}) makes it 0")


def _signals(setup: Setup) -> ca.Function:
    d = setup.design
    x, xi = ca.SX.sym("x", 3), ca.SX.sym("xi", len(d.xi_names))
    xs, xis = [x[i] for i in range(3)], [xi[i] for i in range(xi.numel())]
    p = setup.params
    e = list(d.errors(xs, xis, p))
    V = d.V(e, p)
    _, tau = control_tau(d, xs, xis, setup.pvec)
    return ca.Function("signals", [x, xi], [ca.vertcat(*e), V, ca.vertcat(*tau)])


def _finish(setup: Setup, t, X, XI) -> Trajectory:
    d = setup.design
    n = len(t)
    sig = _signals(setup).map(n)
    E, V, TAU = sig(X.T, XI.T if XI.size else np.zeros((0, n)))
    return Trajectory(d.name, setup.mode, np.asarray(t), X, XI.reshape(n, len(d.xi_names)), E.full().T,
                      V.full().ravel(), TAU.full().T, tuple(d.xi_names), tuple(d.error_names),
                      {n_: d.unit(n_) for n_ in d.xi_names + d.error_names})


def _continuous(setup: Setup) -> Trajectory:
    d = setup.design
    nxi = len(d.xi_names)
    S = ca.SX.sym("s", 3 + nxi)
    x, xi = [S[i] for i in range(3)], [S[3 + i] for i in range(nxi)]
    _, tau = control_tau(d, x, xi, setup.pvec)
    j = setup.inertia
    xdot = dynamics(x, (tau[0] / j[0], tau[1] / j[1]), coupling(*j))
    ode = ca.vertcat(*xdot, *update(d, x, xi, setup.pvec))
    grid = np.linspace(0.0, setup.t_final, MAX_ROWS)
    F = ca.integrator("closed_loop", "cvodes", {"x": S, "ode": ode}, 0.0, list(grid[1:]), CVODES_OPTIONS)
    s0 = np.array(setup.x0 + setup.xi0, float)
    try:
        out = F(x0=s0)["xf"].full()
    except RuntimeError as exc:
        raise RbsteerError(f"CVODES failed on this run: {str(exc).splitlines()[-1]}") from None
    states = np.vstack([s0, out.T])
    return _finish(setup, grid, states[:, :3], states[:, 3:])


def _sampled(setup: Setup) -> Trajectory:
    low = lower(setup.design)
    steps = int(round(setup.t_final / setup.dt))
    acc = sample_function(low, setup.substeps).mapaccum("run", steps, [0, 1], [0, 1])
    n = steps
    X, XI, _ = acc(np.array(setup.x0, float), np.array(setup.xi0, float),
                   np.tile(np.array(setup.pvec, float)[:, None], (1, n)),
                   np.tile(np.array(setup.inertia, float)[:, None], (1, n)), np.full((1, n), setup.dt))
    xs = np.hstack([np.array(setup.x0, float)[:, None], X.full()]).T
    xis = np.hstack([np.array(setup.xi0, float)[:, None], XI.full()]).T if low.nxi else np.zeros((n + 1, 0))
    stride = max(1, int(math.ceil((n + 1) / MAX_ROWS)))
    keep = np.unique(np.append(np.arange(0, n + 1, stride), n))  # always the final sample
    return _finish(setup, keep * setup.dt, xs[keep], xis[keep])


def simulate(setup: Setup) -> Trajectory:
    """Run ``setup``; the torques reported are the control law at each output time (in sampled
    mode, the torque applied over the following sample)."""
    traj = _continuous(setup) if setup.mode == "continuous" else _sampled(setup)
    if not np.all(np.isfinite(traj.x)):
        raise RbsteerError(f"the {setup.mode} run of {setup.design.name} diverged (non-finite state)")
    return traj


def write_csv(traj: Trajectory, path) -> None:
    cols = traj.columns()
    try:
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([h for h, _ in cols])
            for row in zip(*[c for _, c in cols]):
                w.writerow([repr(float(v)) for v in row])
    except OSError as exc:
        raise RbsteerError(f"cannot write {path}: {exc.strerror}") from None


def read_csv(path) -> tuple[list, np.ndarray]:
    """(headers, data) of a CSV written by `write_csv`."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])

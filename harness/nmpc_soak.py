"""The NMPC soak: the generated C step in the flight world, episode after episode, against its targets.

Each episode draws a true body (every plant parameter within ``spread`` of the model's,
redrawn until the plant's rules hold: the triangle inequalities for the rigid body),
an initial state uniform in the ball of radius ``radius``, and a noise stream; the C
controller (the design's own model, its default gains) is given the true state plus
Gaussian noise of ``sigma`` on every axis at every sample and its torque is held for
the sample on the true body (the plant's RK4, `SUBSTEPS` sub-steps). The targets
(issue 22): the final energy never above the initial one (the storage of the design's
fallback on the true body); no torque that is not finite; no code but RBSTEER_OK on
these valid inputs; and the header's worst case, a cold step, true: no warm or
fallback step slower than the slowest cold one. Step times are this thread's CPU time.
A benchmark, `rbsteer bench`; `tests/test_soak.py` runs a short one.
"""

from __future__ import annotations

import dataclasses
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from design.errors import RbsteerError
from design.rti import lower_nmpc

from .nmpc import SUBSTEPS, _fmt, build_nmpc_harness

__all__ = ["SoakReport", "draw_episodes", "soak_design", "build_soak", "soak_nmpc", "format_soak"]


@dataclass
class SoakReport:
    design: str
    episodes: int
    seconds: float
    sigma: float
    spread: float
    radius: float
    e0: np.ndarray  # the true body's storage at x(0), per episode
    e_end: np.ndarray  # at the end
    e_handed: np.ndarray  # at the hand-over to the fallback (NaN: none)
    handed_at: np.ndarray  # the sample of the hand-over (-1: none)
    non_ok: int
    non_finite: int
    handed: int  # episodes in which the fallback took over
    settled: int  # episodes with |x| < 1e-3 from some sample to the end
    times: dict = field(default_factory=dict)  # kind -> (count, p50, p99, max) in ns
    monitor: bool = True  # False: the same design built without its monitor, for comparison

    @property
    def spun_up(self) -> int:
        """Episodes that end with more energy than they started with."""
        return int(np.sum(self.e_end > self.e0))

    @property
    def quiet(self) -> int:
        """Episodes that end with less than 1% of the energy they started with."""
        return int(np.sum(self.e_end < 0.01 * self.e0))

    @property
    def worst_ratio(self) -> float:
        return float(np.max(self.e_end / self.e0))

    @property
    def worst_case_true(self) -> bool:
        """The header's worst case, a cold step: no warm or fallback step took longer than the slowest cold one."""
        cold = self.times.get("cold", (0, 0, 0, 0))[3]
        return all(self.times.get(k, (0, 0, 0, 0))[3] <= cold for k in ("warm", "fallback"))

    @property
    def targets_met(self) -> bool:
        return self.spun_up == 0 and self.non_finite == 0 and self.non_ok == 0 and self.worst_case_true


def draw_episodes(d, episodes: int, spread: float, radius: float, seed: int) -> list:
    """(true plant parameters, x0, noise seed) per episode, the same for the same arguments."""
    pl = d.plant
    model = np.asarray(pl.numeric_values, float)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(episodes):
        for _ in range(1000):
            body = model * rng.uniform(1 - spread, 1 + spread, model.size)
            try:
                pl.check(tuple(body))
                break
            except Exception:  # a rule broken: draw again
                continue
        else:
            raise RbsteerError(f"no body within {spread:g} of the model's meets the plant's rules")
        v = rng.standard_normal(pl.nx)
        x0 = v / np.linalg.norm(v) * radius * rng.uniform() ** (1 / pl.nx)
        out.append((body, x0, int(rng.integers(1, 2**52))))
    return out


def soak_design(design, monitor: bool = True):
    """The design a soak runs: ``design`` itself, or without its monitor (``monitor=False``)."""
    if design.fallback is None:
        raise RbsteerError(f"design {design.name} has no fallback: the soak's energy target needs its storage")
    return design if monitor else dataclasses.replace(design, fallback=None, claims=None)


def build_soak(design, work: str | Path, monitor: bool = True, cc: str | None = None) -> Path:
    """Generate the C of ``design`` (`soak_design`) into ``work``/c and build its soak program there; returns it.
    A build does not depend on the machine's load, so builds may run side by side; a soak runs alone."""
    design = soak_design(design, monitor)
    base = Path(work)
    low = lower_nmpc(design, c_prefix(design))
    c_dir = base / "c"
    generate([design], c_dir)
    return build_nmpc_harness(low, c_dir, base / "obj-soak" / "nmpc_harness", "double", cc)


def soak_nmpc(design, episodes: int = 1000, seconds: float = 60.0, sigma: float = 1e-3, spread: float = 0.1,
              radius: float = 1.5, seed: int = 0, work: str | Path | None = None, cc: str | None = None,
              monitor: bool = True, exe: Path | None = None) -> SoakReport:
    """Run the soak of ``design`` (an `design.nmpc.Nmpc` with a fallback) and return its figures.

    ``monitor=False`` runs the same episodes on the design built without its monitor (its energies
    still measured by the fallback's storage): the comparison the monitor is for. ``exe``: the soak
    program `build_soak` built for the same design and ``monitor`` (else it is built here).
    """
    fb, model = design.fallback, design
    design = soak_design(design, monitor)
    if episodes < 1 or not seconds > 0:
        raise RbsteerError("the soak needs at least one episode of a positive length")
    draws = draw_episodes(design, episodes, spread, radius, seed)
    n = int(round(seconds / design.sample))
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        exe = exe or build_soak(model, base, monitor, cc)
        path = base / "soak.txt"
        head = ["tol 0 0", f"n {n}", f"substeps {SUBSTEPS}", f"dt {design.sample!r}", _fmt(design.x0),
                _fmt(design.vector_defaults), _fmt(design.plant.numeric_values), f"episodes {episodes} {sigma!r}"]
        rows = [f"{_fmt(body)} {_fmt(x0)} {s}" for body, x0, s in draws]
        path.write_text("\n".join(head + rows) + "\n", encoding="utf-8")
        run = subprocess.run([str(exe), "soak", str(path)], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise RbsteerError(f"the soak of {design.name} failed: {run.stderr.strip()}")
    nx, names = design.plant.nx, design.plant.param_names
    e0, e_end, e_handed, handed_at, non_ok, non_finite, handed, settled, times = [], [], [], [], 0, 0, 0, 0, {}
    for line in run.stdout.splitlines():
        parts = line.split()
        if parts[0] == "E":
            i = int(parts[1])
            non_ok += int(parts[2])
            non_finite += int(parts[3])
            handed += int(parts[4]) >= 0
            settled += int(parts[5]) >= 0
            x0, xe, xh = ([float(v) for v in parts[6 + j * nx:6 + (j + 1) * nx]] for j in range(3))
            q = dict(zip(names, (float(v) for v in draws[i][0])))
            e0.append(float(fb.storage(x0, q)))
            e_end.append(float(fb.storage(xe, q)))
            handed_at.append(int(parts[4]))
            e_handed.append(float(fb.storage(xh, q)) if int(parts[4]) >= 0 else float("nan"))
        elif parts[0] == "P":
            times[parts[1]] = (int(parts[2]), float(parts[3]), float(parts[4]), float(parts[5]))
    return SoakReport(design.name, episodes, seconds, sigma, spread, radius, np.array(e0), np.array(e_end),
                      np.array(e_handed), np.array(handed_at), non_ok, non_finite, handed, settled, times, monitor)


def format_soak(r: SoakReport) -> str:
    ms = {k: tuple(v / 1e6 for v in t[1:]) for k, t in r.times.items()}
    steps = "; ".join(f"{k} steps {r.times[k][0]:,}: p50 {m[0]:.3f} ms, p99 {m[1]:.3f}, max {m[2]:.3f}"
                      for k, m in ms.items() if r.times[k][0])
    which = "" if r.monitor else " without its monitor"
    handed = f"fallback took over in {r.handed}; " if r.monitor else ""
    worst = "true" if r.worst_case_true else "FALSE"
    targets = f"; targets {'met' if r.targets_met else 'NOT met'}" if r.monitor else ""
    return (f"soak {r.design}{which}: {r.episodes} episodes of {r.seconds:g} s (gyro noise {r.sigma:g} rad/s, each "
            f"moment within {r.spread:.0%} of the model's, |x(0)| <= {r.radius:g}): final energy above the initial "
            f"in {r.spun_up} (worst E_end/E_0 {r.worst_ratio:.3g}); below 1% of it in {r.quiet}; {r.non_finite} "
            f"torques not finite; {r.non_ok} codes but OK; {handed}|x| < 1e-3 at the end in {r.settled}; {steps}; "
            f"the header's worst case (a cold step) {worst}{targets}")

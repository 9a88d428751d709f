"""Compiled NMPC campaign runs: the generated C step on true bodies, through nmpc_harness.c's campaign mode.

`build_nmpc_runner` compiles, once, the design's generated C (generated afresh into the work
folder, so a design file is served as a built-in is) with ``harness/nmpc_harness.c`` and the
plant's RK4 in double. `NmpcRunner.batch` runs a list of runs in one process of it: each run
its true body and x(0), the noise on each measured x given sample by sample (drawn by the
caller, so that the Python reference, `design.rti.closed_loop`, sees the same numbers), the
torque clipped per axis and reaching the body ``lag`` seconds into the sample. Callers split
a campaign over processes (`rbsteer.nmpc_campaign`).
"""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from design.errors import RbsteerError
from design.rti import lower_nmpc

from .nmpc import SUBSTEPS, _fmt, build_nmpc_harness

__all__ = ["NmpcRunner", "RunResult", "build_nmpc_runner", "run_lines"]


@dataclass(frozen=True)
class RunResult:
    non_ok: int  # steps whose code was not RBSTEER_OK
    non_finite: int  # torques that were not finite
    settled_at: int  # the sample from which the true |x| < tol to the end; -1: not settled
    peak: float  # the largest |tau| applied
    x_end: tuple


@dataclass(frozen=True)
class NmpcRunner:
    exe: Path
    design: object
    substeps: int = SUBSTEPS

    def batch(self, params, runs, n: int, dt: float, noise=None, tol: float = 1e-3, lag: float = 0.0,
              clip: float | None = None) -> list[RunResult]:
        """Run ``runs`` ((true plant parameters, x0) each) for ``n`` samples of ``dt`` with the controller's
        run-time vector ``params``; ``noise``: an array (runs, n, nx) added to the measured x, or None."""
        d = self.design
        nx = d.plant.nx
        if noise is not None and np.shape(noise) != (len(runs), n, nx):
            raise ValueError(f"noise must have the shape {(len(runs), n, nx)}, got {np.shape(noise)}")
        head = ["tol 0 0", f"n {n}", f"substeps {self.substeps}", f"dt {dt!r}", _fmt(d.x0), _fmt(params),
                _fmt(d.plant.numeric_values), f"runs {len(runs)} {tol!r} {lag!r} {float(clip or 0.0)!r}"]
        rows = [f"{_fmt(pp)} {_fmt(x0)}" for pp, x0 in runs]
        return [RunResult(int(p[2]), int(p[3]), int(p[4]), float(p[5]), tuple(float(v) for v in p[6:6 + nx]))
                for p in run_lines(self.exe, "campaign", head + rows, noise, d.name, len(runs))]


def run_lines(exe, mode: str, lines: list, noise, name: str, runs: int) -> list:
    """Run ``exe mode FILE NOISE`` on ``lines`` (FILE) and ``noise`` (an array written as doubles, or None: "-");
    the fields of each "R ..." line it prints, one a run, checked to be ``runs`` of them."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "runs.txt"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        noise_arg = "-"
        if noise is not None:
            noise_arg = str(Path(tmp) / "noise.bin")
            np.ascontiguousarray(noise, dtype=np.float64).tofile(noise_arg)
        run = subprocess.run([str(exe), mode, str(path), noise_arg], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise RbsteerError(f"the compiled runs of {name} failed: {run.stderr.strip() or run.returncode}")
    out = [p for p in (line.split() for line in run.stdout.splitlines()) if p and p[0] == "R"]
    if len(out) != runs:
        raise RbsteerError(f"the compiled runs of {name} gave {len(out)} results for {runs} runs")
    return out


def build_nmpc_runner(design, work: Path, cc: str | None = None) -> NmpcRunner:
    """Generate ``design``'s C into ``work`` and compile nmpc_harness.c's campaign program of it (double, -O2)."""
    work = Path(work)
    low = lower_nmpc(design, c_prefix(design))
    c_dir = work / "c"
    generate([design], c_dir)
    return NmpcRunner(build_nmpc_harness(low, c_dir, work / "obj-runs" / "nmpc_harness", "double", cc), design)

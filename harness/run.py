"""`rbsteer harness`: generate, compile, and run both harness modes for a design."""

from __future__ import annotations

import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from codegen.generate import generate
from codegen.lowering import lower

from .build import compile_harness
from .closed_loop import ClosedLoopSetup, simulate, write_closed_loop
from .vectors import N_RANDOM, build_vectors, write_vectors

__all__ = ["ModeResult", "HarnessResult", "run_harness", "CLOSED_LOOP_TOL"]

#: Closed-loop agreement, relative to max(1, |value|). Double: the issue's 1e-9. Float: the
#: controller runs in single precision while the plant and Python run in double.
CLOSED_LOOP_TOL = {"double": 1e-9, "float": 1e-4}
_SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed$", re.M)


@dataclass
class ModeResult:
    mode: str
    passed: int
    failed: int
    output: str
    returncode: int

    @property
    def ok(self) -> bool:
        return self.returncode == 0 and self.failed == 0 and self.passed > 0


@dataclass
class HarnessResult:
    design: str
    real: str
    modes: list

    @property
    def ok(self) -> bool:
        return all(m.ok for m in self.modes)

    @property
    def passed(self) -> int:
        return sum(m.passed for m in self.modes)

    @property
    def failed(self) -> int:
        return sum(m.failed for m in self.modes)


def _run_mode(exe: Path, mode: str, path: Path | None = None, *more: str) -> ModeResult:
    cmd = [str(exe), mode] + ([str(path)] if path is not None else []) + list(more)
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    text = run.stdout + run.stderr
    m = _SUMMARY.search(run.stdout)
    passed, failed = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    return ModeResult(mode, passed, failed, text.strip(), run.returncode)


def run_harness(design, real: str = "double", method: str = "rk4", sanitize: bool = False,
                work: str | Path | None = None, n_random: int = N_RANDOM, steps: int = 20000,
                cc: str | None = None, generated: str | Path | None = None) -> HarnessResult:
    """Generate the design's C afresh (or read it from ``generated``, a folder `generate` wrote it into with
    ``method``), build the harness, run mode 1 (vectors), mode 2 (closed loop) and the API checks (null
    pointers, defaults, independent instances)."""
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        low = lower(design, method)
        c_dir = Path(generated) if generated else base / "c"
        if not generated:
            generate([design], c_dir, method)
        exe = compile_harness(low, c_dir, base / f"obj-{real}" / "harness", real, cc, sanitize)
        vec = base / f"vectors-{real}.txt"
        write_vectors(vec, low, build_vectors(low, real, n_random), real)
        setup = ClosedLoopSetup(tuple(design.x0), tuple(design.xi0), design.vector_defaults,
                                tuple(design.plant.numeric_values), steps=steps, tol=CLOSED_LOOP_TOL[real])
        loop = base / f"closed-loop-{real}.txt"
        write_closed_loop(loop, setup, simulate(low, setup))
        modes = [_run_mode(exe, "vectors", vec), _run_mode(exe, "closed-loop", loop), _run_mode(exe, "api")]
        return HarnessResult(design.name, real, modes)

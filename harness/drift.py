"""Controller states over a long noisy closed loop, float build against double build (`python -m harness.drift`).

The same noise sequence reaches both builds (harness/drift.c); the float build's
estimates must end within 1% of the largest change any estimate made in the double
build. Run as a module it prints the figures for paper-adaptive at 10^7 steps.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from codegen.generate import generate
from codegen.lowering import lower
from codegen.toolchain import STD_FLAGS, WARN_FLAGS

from .build import HarnessBuildError, _run, find_compiler, write_plant_c

__all__ = ["Drift", "drift", "run_drift"]


@dataclass
class Drift:
    design: str
    steps: int
    start: list
    double: list
    float: list

    @property
    def largest_change(self) -> float:
        return max((abs(b - a) for a, b in zip(self.start, self.double)), default=0.0)

    @property
    def worst(self) -> float:
        """max |float - double| over the estimates, as a fraction of the largest change in double."""
        diff = max((abs(f - d) for f, d in zip(self.float, self.double)), default=0.0)
        return diff / self.largest_change if self.largest_change else 0.0


def run_drift(low, real: str, work: Path, steps: int, sigma: float, seed: int, cc: str | None = None) -> list:
    """Build drift.c for ``real`` and run it; the controller states at the end."""
    cc = cc or find_compiler()
    d = low.design
    c_dir, obj = work / "c", work / f"drift-{real}"
    obj.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(d.plant, obj)
    src = Path(str(resources.files("harness").joinpath("drift.c")))
    flags = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{obj}"]
    objects = []
    for unit, extra in [(c_dir / f"{low.prefix}.c", []), (c_dir / f"{low.prefix}_casadi.c", []),
                        (obj / "rbsteer_plant_rk4.c", []),
                        (src, [f"-DRBS={low.prefix}", f"-DRBS_UP={low.prefix.upper()}",
                               f'-DRBS_HEADER="{low.prefix}.h"', f"-DRBS_NPP={npp}"])]:
        o = obj / (unit.stem + ".o")
        _run([cc, *flags, *extra, "-c", str(unit), "-o", str(o)], unit)
        objects.append(str(o))
    exe = obj / "drift"
    _run([cc, *objects, "-o", str(exe), "-lm"], exe)
    args = [str(steps), "1e-3", repr(sigma), str(seed), *map(repr, d.x0), *map(repr, d.xi0),
            *map(repr, d.vector_defaults), *map(repr, d.plant.numeric_values)]
    run = subprocess.run([str(exe), *args], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise HarnessBuildError(f"drift ({real}) failed: {run.stderr.strip()}")
    return [float(line.split()[2]) for line in run.stdout.splitlines() if line.startswith("xi ")]


def drift(design, steps: int = 10_000_000, sigma: float = 1e-3, seed: int = 2017) -> Drift:
    """The design's controller states after ``steps`` noisy samples, in double and in float."""
    low = lower(design)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        generate([design], work / "c")
        dbl = run_drift(low, "double", work, steps, sigma, seed)
        flt = run_drift(low, "float", work, steps, sigma, seed)
    return Drift(design.name, steps, list(design.xi0), dbl, flt)


if __name__ == "__main__":
    from design.library import builtin

    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000_000
    r = drift(builtin("paper-adaptive"), steps)
    for name, a, dv, fv in zip(builtin("paper-adaptive").xi_names, r.start, r.double, r.float):
        print(f"{name:<12} start {a:+.6g}  double {dv:+.10g}  float {fv:+.10g}  |float - double| {abs(fv - dv):.3g}")
    print(f"{steps} steps, sigma 1e-3 rad/s: largest change in double {r.largest_change:.4g}; "
          f"worst |float - double| = {100 * r.worst:.3g}% of it (bound 1%)")

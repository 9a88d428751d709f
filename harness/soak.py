"""Soak benchmark: the paper's adaptive law and paper-adaptive-robust, side by side, in C, under sensor noise.

Run ``python -m harness.soak [--steps N] [--noise SIGMA] [--dt DT]``: it builds
``harness/soak.c`` against each design's generated C (``generated_c/``) and the
plant's RK4 step, runs both from x = (0.5, 0.5, 0.5) with the same noise
sequence, and prints the coupling estimates at ten times. A benchmark that
prints figures, not a test.

Accelerated run: the paper's estimates drift at a rate proportional to the
noise variance (≈ 2.15e-6 /s at 1e-3 rad/s, dt = 1 ms), so N steps at noise
k·sigma accumulate the drift of k²·N steps at sigma. The default (1e7 steps at
1e-2 rad/s) is equivalent, for the drift, to 1e9 steps at 1e-3 rad/s.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, WARN_FLAGS
from design.library import builtin

from .build import PLANT_FUNCTION, find_compiler, write_plant_c

__all__ = ["DESIGNS", "build", "main", "run"]

DESIGNS = ("paper-adaptive", "paper-adaptive-robust")
ESTIMATES = ("J23_hat", "J31_hat", "J12_hat")


def build(name: str, c_dir: Path, out_dir: Path) -> Path:
    """The soak binary of design ``name``, from its generated C in ``c_dir``."""
    d = builtin(name)
    prefix, cc = c_prefix(d), find_compiler()
    out_dir.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(d.plant, out_dir)
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", "-DRBSTEER_REAL=double", f"-I{c_dir}", f"-I{out_dir}"]
    soak_c = Path(str(resources.files("harness").joinpath("soak.c")))
    units = [(c_dir / f"{prefix}.c", []), (c_dir / f"{prefix}_casadi.c", []),  # clean C: no per-file flags
             (out_dir / f"{PLANT_FUNCTION}.c", []),
             (soak_c, [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"',
                       f"-DRBS_NPP={npp}"])]
    objects = []
    for src, extra in units:
        obj = out_dir / f"{prefix}-{src.stem}.o"
        subprocess.run([cc, *common, *extra, "-c", str(src), "-o", str(obj)], check=True)
        objects.append(str(obj))
    exe = out_dir / f"soak-{prefix}"
    subprocess.run([cc, *objects, "-o", str(exe), "-lm"], check=True)
    return exe


def run(exe: Path, steps: int, dt: float, noise: float, reports: int = 10, seed: int = 1) -> list[list[float]]:
    out = subprocess.run([str(exe), str(steps), repr(dt), repr(noise), str(reports), str(seed)],
                         capture_output=True, text=True, check=True).stdout
    return [[float(v) for v in line.split()] for line in out.splitlines()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.soak", description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000_000)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--noise", type=float, default=1e-2)
    ap.add_argument("--c-dir", default="generated_c")
    args = ap.parse_args(argv)
    rows, seconds = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in DESIGNS:
            exe = build(name, Path(args.c_dir), Path(tmp))
            t0 = time.perf_counter()
            rows[name] = run(exe, args.steps, args.dt, args.noise)
            seconds[name] = time.perf_counter() - t0
    J = builtin("paper-adaptive").plant.evaluate((900.0, 800.0, 600.0))
    equiv = args.steps * (args.noise / 1e-3) ** 2
    print(f"soak: {args.steps:.3g} steps of {args.dt:g} s, noise {args.noise:g} rad/s on x "
          f"(drift-equivalent to {equiv:.3g} steps at 1e-3 rad/s); true J23 = {J['J23']:.4g}, "
          f"J31 = {J['J31']:.4g}, J12 = {J['J12']:.4g}")
    head = "".join(f" | {n}: " + " ".join(f"{e:>10}" for e in ESTIMATES) for n in DESIGNS)
    print(f"{'t [s]':>10}{head}")
    for a, b in zip(rows[DESIGNS[0]], rows[DESIGNS[1]]):
        cells = "".join(f" | {' ' * (len(n) + 1)} " + " ".join(f"{v:10.4g}" for v in r[-4:-1])
                        for n, r in zip(DESIGNS, (a, b)))
        print(f"{a[1]:10.4g}{cells}")
    for n in DESIGNS:
        print(f"{n}: {seconds[n]:.1f} s wall, {seconds[n] / args.steps * 1e9:.0f} ns/step, "
              f"{int(rows[n][-1][-1])} refused steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())

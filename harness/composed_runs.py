"""Compiled runs of a composition: its estimator's and its controller's generated C in one loop (harness/composed.c).

`build_composed_runner` generates the composition's C afresh into the work folder: its glue (the call
sequence its header states, the map from the estimator's outputs to the controller's run-time vector,
CasADi's C of it, and the re-plan rule: codegen/kinds/composition) and both parts', all with the strict
flags a firmware build uses; it compiles ``harness/composed.c`` with them and the plant's RK4, in double
or, where both parts allow, in float. `ComposedRunner.batch` runs a list of runs in one process:
each its true body, x(0) and noise seed (the gyros' noise drawn in C by harness/noise.h, the numbers
`harness.noise.gaussian_stream` draws for the Python reference), or the noise given as an array.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
from design.errors import RbsteerError

from .build import PLANT_FUNCTION, SANITIZE_FLAGS, find_compiler, link_program, write_plant_c
from .nmpc_runs import run_lines

__all__ = ["ComposedRunner", "ComposedResult", "build_composed_runner"]


@dataclass(frozen=True)
class ComposedResult:
    non_ok_estimator: int
    non_ok_controller: int
    non_finite: int  # commands that were not finite
    refused: int  # controller samples whose mapped parameters params_set refused (the last ones kept)
    replans: int  # cold starts for a change of sign
    settled_at: int  # the gyro sample from which the true |x| < tol to the end; -1: not settled
    peak: float
    estimator_ns: float  # the run's slowest estimator step, this thread's CPU time
    controller_ns: float  # and controller step
    x_end: tuple
    out_end: tuple  # the estimator's last outputs
    out_check: tuple  # its outputs after the gyro sample ``check`` of `ComposedRunner.batch` (zeros: none)


@dataclass(frozen=True)
class ComposedRunner:
    exe: Path
    composition: object

    def batch(self, params, runs, n: int, tol: float = 1e-3, delay: int = 0, clip: float | None = None,
              sigma: float = 0.0, noise=None, check: int = -1) -> list[ComposedResult]:
        """Run ``runs`` ((true plant parameters, x0, seed) each) for ``n`` gyro samples with the controller's
        run-time vector ``params``; ``noise``: an array (runs, n, nx) to add instead of drawing it; ``check``: a
        gyro sample after which the estimator's outputs are reported too."""
        c = self.composition
        nx, no = c.plant.nx, 2 * c.estimator.nz
        if noise is not None and np.shape(noise) != (len(runs), n, nx):
            raise ValueError(f"noise must have the shape {(len(runs), n, nx)}, got {np.shape(noise)}")
        head = [f"n {n}", f"every {c.every}", f"check {int(check)}", f"dt {c.gyro_dt!r} {c.controller_sample!r}",
                "p " + " ".join(repr(float(v)) for v in params),
                f"runs {len(runs)} {tol!r} {int(delay)} {float(clip or 0.0)!r} {float(sigma)!r}"]
        rows = [" ".join(repr(float(v)) for v in (*pp, *x0)) + f" {int(seed)}" for pp, x0, seed in runs]
        return [ComposedResult(*(int(v) for v in p[2:8]), float(p[8]), float(p[9]), float(p[10]),
                               tuple(float(v) for v in p[11:11 + nx]), tuple(float(v) for v in p[11 + nx:11 + nx + no]),
                               tuple(float(v) for v in p[11 + nx + no:11 + nx + 2 * no]))
                for p in run_lines(self.exe, "runs", head + rows, noise, c.name, len(runs))]


def build_composed_runner(c, work: Path, cc: str | None = None, opt: str = "-O2", real: str = "double",
                          sanitize: bool = False) -> ComposedRunner:
    """Generate the composition's C (its glue and its parts') into ``work`` and compile harness/composed.c with it in
    ``real`` (double, or float where both parts are validated in it); ``sanitize``: under AddressSanitizer and UBSan."""
    if real not in c.precisions:
        raise RbsteerError(f"composition {c.name} is validated in {', '.join(c.precisions)} only, not {real}: "
                           f"{'; '.join(w for w in (q.precision_refusal(real) for q in c.parts) if w)}")
    cc = cc or find_compiler()
    work = Path(work)
    c_dir, obj = work / "c", work / f"obj-composed-{real}"
    obj.mkdir(parents=True, exist_ok=True)
    generate([c], c_dir)
    npp = write_plant_c(c.plant, obj)
    src = Path(str(resources.files("harness").joinpath("composed.c")))
    est, ctl, cmp = c_prefix(c.estimator), c_prefix(c.controller), c_prefix(c)
    strict = list(STRICT_FLAGS)
    units = [*((c_dir / f"{q}{tail}.c", strict) for q in (est, ctl, cmp) for tail in ("", "_casadi")),
             (obj / f"{PLANT_FUNCTION}.c", []),
             (src, [f"-DEST={est}", f"-DEST_UP={est.upper()}", f"-DCTL={ctl}", f"-DCTL_UP={ctl.upper()}",
                    f"-DCMP={cmp}", f'-DCMP_HEADER="{cmp}.h"', f"-DRBS_NPP={npp}"])]
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", opt, f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{obj}",
              f"-I{src.parent}", *(SANITIZE_FLAGS if sanitize else ())]
    return ComposedRunner(link_program(cc, common, units, obj / "composed", sanitize=sanitize), c)

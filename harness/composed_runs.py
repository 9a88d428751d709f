"""Compiled runs of a composition: its estimator's and its controller's generated C in one loop (harness/composed.c).

`build_composed_runner` generates both parts' C afresh into the work folder (with the strict flags
a firmware build uses), the plant's RK4 and the map from the estimator's outputs to the plant's
parameters (the composition's ``parameters``, CasADi's C of it: no second copy of the map), and
compiles ``harness/composed.c`` with them. `ComposedRunner.batch` runs a list of runs in one process:
each its true body, x(0) and noise seed (the gyros' noise drawn in C by harness/noise.h, the numbers
`harness.noise.gaussian_stream` draws for the Python reference), or the noise given as an array.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS

from .build import PLANT_FUNCTION, find_compiler, link_program, write_function_c, write_plant_c
from .nmpc_runs import run_lines

__all__ = ["ComposedRunner", "ComposedResult", "build_composed_runner", "MAP_FUNCTION", "params_function"]

#: The C name of the map from the estimator's outputs to the plant's parameters.
MAP_FUNCTION = "rbsteer_composed_params"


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


def params_function(c) -> ca.Function:
    """The composition's map as a CasADi Function: (the estimator's outputs, the controller's run-time vector) ->
    that vector with the plant's parameters and the tuned gains from the estimates (`Composition.controller_vector`)."""
    est = c.estimator
    nx, names = est.plant.nx, est.estimated_names
    out = ca.SX.sym("out", 2 * est.nz)
    p = ca.SX.sym("p", len(c.controller.vector_names))
    e = {n: out[nx + i] for i, n in enumerate(names)}
    v = c.controller_vector(e, [out[i] for i in range(nx)], [p[i] for i in range(p.numel())])
    return ca.Function(MAP_FUNCTION, [out, p], [ca.vertcat(*v)], ["out", "p"], ["p_next"])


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
        names = c.estimator.estimated_names
        watch = [nx + names.index(q) for q in c.replan_on]
        head = [f"n {n}", f"every {c.every}", f"check {int(check)}", f"dt {c.gyro_dt!r} {c.controller_sample!r}",
                "p " + " ".join(repr(float(v)) for v in params),
                f"replan {len(watch)} {float(c.replan_change)!r} " + " ".join(map(str, watch)),
                f"runs {len(runs)} {tol!r} {int(delay)} {float(clip or 0.0)!r} {float(sigma)!r}"]
        rows = [" ".join(repr(float(v)) for v in (*pp, *x0)) + f" {int(seed)}" for pp, x0, seed in runs]
        return [ComposedResult(*(int(v) for v in p[2:8]), float(p[8]), float(p[9]), float(p[10]),
                               tuple(float(v) for v in p[11:11 + nx]), tuple(float(v) for v in p[11 + nx:11 + nx + no]),
                               tuple(float(v) for v in p[11 + nx + no:11 + nx + 2 * no]))
                for p in run_lines(self.exe, "runs", head + rows, noise, c.name, len(runs))]


def build_composed_runner(c, work: Path, cc: str | None = None, opt: str = "-O2") -> ComposedRunner:
    """Generate the parts' C and the map's into ``work`` and compile harness/composed.c of them (double)."""
    cc = cc or find_compiler()
    work = Path(work)
    c_dir, obj = work / "c", work / "obj-composed"
    obj.mkdir(parents=True, exist_ok=True)
    generate([c.estimator, c.controller], c_dir)
    npp = write_plant_c(c.plant, obj)
    write_function_c(params_function(c), obj)
    src = Path(str(resources.files("harness").joinpath("composed.c")))
    est, ctl = c_prefix(c.estimator), c_prefix(c.controller)
    strict = list(STRICT_FLAGS)
    units = [(c_dir / f"{est}.c", strict), (c_dir / f"{est}_casadi.c", strict), (c_dir / f"{ctl}.c", strict),
             (c_dir / f"{ctl}_casadi.c", strict), (obj / f"{PLANT_FUNCTION}.c", []), (obj / f"{MAP_FUNCTION}.c", []),
             (src, [f"-DEST={est}", f"-DEST_UP={est.upper()}", f'-DEST_HEADER="{est}.h"', f"-DCTL={ctl}",
                    f"-DCTL_UP={ctl.upper()}", f'-DCTL_HEADER="{ctl}.h"', f"-DRBS_NPP={npp}"])]
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", opt, "-DRBSTEER_REAL=double", f"-I{c_dir}", f"-I{obj}",
              f"-I{src.parent}"]
    return ComposedRunner(link_program(cc, common, units, obj / "composed"), c)

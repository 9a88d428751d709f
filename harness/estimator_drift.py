"""An estimator's float build against its double build over a long noisy run (`python -m harness.estimator_drift`).

harness/estimator_drift.c drives the true body (the nominal one, or ``body``) with a law of its true state in
double, so that both builds are given the same gyro samples and torques whatever they estimate, and steps
the estimator at every sample. The target (issue 18 §2): after 1e7 steps the float build's estimates of the
plant's quantities (for the rigid body J23, J31, J12, b1, b2) within 1% of the double build's, and its
covariance still symmetric positive definite. Run as a module it prints the figures for ekf-rigid-body at
1e7 steps; `rbsteer bench` prints the same row.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS

from .build import HarnessBuildError, find_compiler, link_program, write_plant_c

__all__ = ["EstimatorDrift", "estimator_drift", "format_estimator_drift", "BOUND"]

#: The target: the float build's estimates within this part of the double build's.
BOUND = 0.01
#: The drive: each actuated rate tracks AMPLITUDE sin(w_i t), tau_i = -GAIN (x_i - AMPLITUDE sin(w_i t)).
GAIN, AMPLITUDE, FREQUENCIES = 200.0, 0.3, (0.5, 0.8)
X0 = (0.0, 0.0, 0.3)


@dataclass
class EstimatorDrift:
    design: str
    steps: int
    sigma: float
    names: tuple  # the estimated quantities
    truth: tuple  # their true values
    double: np.ndarray  # their estimates at the end, double build
    float: np.ndarray  # float build
    covariance: dict  # precision -> the covariance at the end (nz x nz)
    codes: dict  # precision -> steps that did not return RBSTEER_OK

    @property
    def worst(self) -> float:
        """max |float - double| / |double| over the estimated quantities."""
        return float(np.max(np.abs(self.float - self.double) / np.abs(self.double)))

    def positive_definite(self, real: str) -> bool:
        """The covariance at the end symmetric to its precision and with a Cholesky factor."""
        P = self.covariance[real]
        eps = np.finfo(np.float32 if real == "float" else np.float64).eps
        if np.max(np.abs(P - P.T)) > 8 * eps * np.max(np.abs(P)):
            return False
        try:
            np.linalg.cholesky(P)
            return True
        except np.linalg.LinAlgError:
            return False

    @property
    def holds(self) -> bool:
        return (self.worst <= BOUND and all(self.positive_definite(r) for r in self.covariance)
                and not any(self.codes.values()))


def _run(d, real: str, work: Path, steps: int, sigma: float, seed: int, body, cc: str | None) -> tuple:
    cc = cc or find_compiler()
    prefix = c_prefix(d)
    c_dir, obj = work / "c", work / f"estimator-drift-{real}"
    obj.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(d.plant, obj)
    src = Path(str(resources.files("harness").joinpath("estimator_drift.c")))
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{obj}",
              f"-I{src.parent}"]
    strict = list(STRICT_FLAGS)
    units = [(c_dir / f"{prefix}.c", strict), (c_dir / f"{prefix}_casadi.c", strict), (obj / "rbsteer_plant_rk4.c", []),
             (src, [f"-DEST={prefix}", f"-DEST_UP={prefix.upper()}", f'-DEST_HEADER="{prefix}.h"',
                    f"-DRBS_NPP={npp}"])]
    exe = link_program(cc, common, units, obj / "estimator_drift")
    args = [str(steps), repr(d.sample), repr(sigma), str(seed), repr(GAIN),
            repr(AMPLITUDE), *map(repr, FREQUENCIES), *map(repr, X0), *map(repr, d.vector_defaults),
            *map(repr, body)]
    run = subprocess.run([str(exe), *args], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise HarnessBuildError(f"estimator_drift ({real}) failed: {run.stderr.strip()}")
    out, P, codes = [], [], 0
    for line in run.stdout.splitlines():
        tag, *rest = line.split()
        if tag == "out":
            out.append(float(rest[1]))
        elif tag == "P":
            P.append(float(rest[1]))
        elif tag == "codes":
            codes = int(rest[0])
    n = d.nz
    return np.array(out), np.array(P).reshape(n, n), codes


def estimator_drift(design, steps: int = 10_000_000, sigma: float = 1e-3, seed: int = 2017, body=None,
                    cc: str | None = None) -> EstimatorDrift:
    """The estimator's estimates after ``steps`` noisy samples on ``body`` (default: a body 5% off the nominal one
    on each axis), in double and in float."""
    pl = design.plant
    body = tuple(body) if body is not None else tuple(v * f for v, f in zip(pl.numeric_values, (1.05, 0.95, 1.05)))
    pl.check(body)
    nx, names = pl.nx, design.estimated_names
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        generate([design], work / "c")
        runs = {r: _run(design, r, work, steps, sigma, seed, body, cc) for r in ("double", "float")}
    base = pl.evaluate(dict(zip(pl.param_names, body)))
    truth = tuple(float(q.value(base)) for q in design.estimated)
    est = {r: runs[r][0][nx:nx + len(names)] for r in runs}
    return EstimatorDrift(design.name, steps, sigma, tuple(names), truth, est["double"], est["float"],
                          {r: runs[r][1] for r in runs}, {r: runs[r][2] for r in runs})


def format_estimator_drift(r: EstimatorDrift) -> str:
    pairs = ", ".join(f"{n} {d:.6g} / {f:.6g} (true {t:.6g})"
                      for n, d, f, t in zip(r.names, r.double, r.float, r.truth))
    pd = "; ".join(f"{k} covariance {'positive definite' if r.positive_definite(k) else 'NOT positive definite'}"
                   for k in r.covariance)
    return (f"estimator drift {r.design}: {r.steps:,} steps at sigma {r.sigma:g} rad/s, estimates double / float: "
            f"{pairs}; worst |float - double| = {100 * r.worst:.3g}% of double (bound {100 * BOUND:g}%); {pd}; "
            f"codes but OK: {r.codes['double']}, {r.codes['float']}; target {'met' if r.holds else 'NOT met'}")


if __name__ == "__main__":
    from design.library import builtin

    print(format_estimator_drift(estimator_drift(builtin("ekf-rigid-body"),
                                                 int(sys.argv[1]) if len(sys.argv) > 1 else 10_000_000)))

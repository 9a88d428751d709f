"""The C harness of an estimator: its generated C against CasADi's virtual machine (design.ekf), on vectors.

Vectors: the samples of one run of the reference filter in its trial's world (gyro noise, a true body
drawn from the filter's prior, the trial's torques), cold and warm, each record with the state
before (the reference's, so every record checks one step, not an accumulated run), the torque, the
outputs and the state after; then bad inputs, one per check of the C API, with the code expected,
zero outputs and the state untouched.

Tolerances (`TOLERANCES`), as |C - VM| <= abs max|VM| + rel |VM| over each array (the outputs, the
estimate, the covariance), max|VM| the array's largest entry (a covariance's off-diagonal entries are
differences, so a relative bound per entry would ask float for digits it cannot keep):

- double: the C runs CasADi's operations in CasADi's order; the tolerance leaves room for a libm that
  rounds differently
  (measured: 0 on every record of the built-in);
- float: one step from the double state rounded to float; measured worst 8.1e-7 (outputs), 4.7e-7
  (estimate) and 1.8e-7 (covariance) of each array's largest entry on the built-in; asserted at 1e-4.
"""

from __future__ import annotations

import math
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from codegen.api import CODE
from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
from design.ekf import EkfReference, lower_ekf
from design.errors import RbsteerError

from .build import SANITIZE_FLAGS, find_compiler, link_program
from .run import HarnessResult, _run_mode

__all__ = ["TOLERANCES", "estimator_vectors", "build_estimator_harness", "run_estimator_harness", "SAMPLES"]

#: (abs, rel) per precision; see the module docstring.
TOLERANCES = {"double": (1e-12, 1e-12), "float": (1e-4, 1e-4)}
#: Samples of the reference run in the vectors.
SAMPLES = 400


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _record(rc, x, tau, dt, p, state, out, nxt) -> str:
    return " ".join(["R", str(rc), _fmt(x), _fmt(tau), repr(float(dt)), _fmt(p), str(int(state["warm"])),
                     _fmt(state["z"]), _fmt(state["P"]), _fmt(out), _fmt(nxt["z"]), _fmt(nxt["P"])])


#: The estimate of x that makes the prediction overflow in each precision (its square is above the largest value).
OVERFLOW = {"double": 1e200, "float": 1e30}


def _bad_inputs(d, p, warm, real):
    """(x, tau, dt, p, state, code): one record per check of the C API, in its documented order."""
    x, tau, dt = np.asarray(d.plant.x0, float), np.zeros(d.plant.nu), d.sample
    names = list(d.vector_names)

    def with_param(name, value):
        q = np.array(p, float)
        q[names.index(name)] = value
        return q

    bad_z = dict(warm, z=np.array(warm["z"]))
    bad_z["z"][3] = math.nan
    bad_p = dict(warm, P=np.array(warm["P"]))
    bad_p["P"][5] = math.inf
    out = [(np.array([math.nan, 0, 0]), tau, dt, p, warm, CODE["ERR_X"]),
           (x, np.array([math.inf, 0.0]), dt, p, warm, CODE["ERR_X"]),
           (x, tau, 0.0, p, warm, CODE["ERR_DT"]), (x, tau, -1e-3, p, warm, CODE["ERR_DT"]),
           (x, tau, math.nan, p, warm, CODE["ERR_DT"]),
           (np.array([math.nan, 0, 0]), tau, 0.0, p, warm, CODE["ERR_X"]),  # x before dt
           (x, tau, 0.0, with_param("r", -1.0), warm, CODE["ERR_DT"]),  # dt before the parameters
           (x, tau, dt, with_param("j1", -1.0), warm, CODE["ERR_PARAM"]),
           (x, tau, dt, with_param("j3", 2000.0), warm, CODE["ERR_PARAM"])]
    out += [(x, tau, dt, with_param(g, 0.0), warm, CODE["ERR_PARAM"]) for g in d.gain_names]
    out += [(x, tau, dt, p, bad_z, CODE["ERR_STATE"]), (x, tau, dt, p, bad_p, CODE["ERR_STATE"]),
            (x, tau, dt, p, dict(warm, warm=2), CODE["ERR_STATE"]),
            (x, tau, dt, with_param("r", 0.0), bad_z, CODE["ERR_PARAM"])]  # the parameters before the state
    huge = dict(warm, z=np.array(warm["z"]))
    huge["z"][:d.plant.nx] = OVERFLOW[real]  # the prediction overflows
    out.append((x, tau, dt, p, huge, CODE["ERR_RESULT"]))
    return out


def estimator_vectors(low, real: str = "double", samples: int = SAMPLES, seed: int = 2) -> list[str]:
    """The vector file's records: a reference run in the trial's world, then the bad inputs."""
    d = low.design
    t = d.trial
    ref = EkfReference(low)
    p = np.asarray(d.vector_defaults, float)
    rng = np.random.default_rng(seed)
    _, _, p0 = d.noise(list(p))
    eta = np.asarray(d.project(list(np.asarray(d.nominal(list(p))) + np.sqrt(p0) * rng.standard_normal(len(p0)))))
    z = np.concatenate([np.asarray(d.plant.x0, float), eta])
    state, tau, lines = ref.init(), np.zeros(d.plant.nu), []
    warm = None
    for k in range(samples):
        y = z[:d.plant.nx] + t.gyro_sigma * rng.standard_normal(d.plant.nx)
        out, nxt = ref.step(state, y, tau, p, d.sample)
        lines.append(_record(0, y, tau, d.sample, p, state, out, nxt))
        state, warm = nxt, warm or nxt
        z = np.asarray(d.discrete(list(z), list(tau), list(p), d.sample), float)
        tau = np.array([t.amplitude * math.sin(2 * math.pi * k * d.sample / t.periods[i]) for i in range(d.plant.nu)])
    zeros = {"z": np.zeros(d.nz), "P": np.zeros(d.nz * d.nz)}
    for x, tau, dt, q, st, code in _bad_inputs(d, p, warm, real):
        if code == CODE["ERR_RESULT"] and real == "double":  # the reference says so too
            out, _ = ref.step(st, x, tau, q, dt)
            assert not np.all(np.isfinite(out)), "the overflow record must overflow"
        lines.append(_record(code, x, tau, dt, q, st, np.zeros(low.nout), zeros))
    return lines


def build_estimator_harness(low, c_dir: Path, out: Path, real: str = "double", cc: str | None = None,
                            sanitize: bool = False) -> Path:
    """Compile the design's generated C (strict flags) and harness/estimator_harness.c into ``out``."""
    cc = cc or find_compiler()
    c_dir, out = Path(c_dir), Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    src = Path(str(resources.files("harness").joinpath("estimator_harness.c")))
    prefix = low.prefix
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{src.parent}",
              *(SANITIZE_FLAGS if sanitize else ())]
    units = [(c_dir / f"{prefix}.c", list(STRICT_FLAGS)), (c_dir / f"{prefix}_casadi.c", list(STRICT_FLAGS)),
             (src, [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"'])]
    return link_program(cc, common, units, out, sanitize)


def run_estimator_harness(design, real: str = "double", sanitize: bool = False, work: str | Path | None = None,
                          cc: str | None = None, generated: str | Path | None = None) -> HarnessResult:
    """Generate the design's C afresh (or read it from ``generated``), build the estimator harness, run the
    vectors and the API checks."""
    if real not in design.precisions:
        raise RbsteerError(f"design {design.name} is validated in {', '.join(design.precisions)} only")
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        low = lower_ekf(design, c_prefix(design))
        c_dir = Path(generated) if generated else base / "c"
        if not generated:
            generate([design], c_dir)
        exe = build_estimator_harness(low, c_dir, base / f"obj-{real}" / "estimator_harness", real, cc, sanitize)
        vec = base / f"vectors-{real}.txt"
        tol = TOLERANCES[real]
        lines = [f"tol {tol[0]!r} {tol[1]!r}", *estimator_vectors(low, real)]
        vec.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return HarnessResult(design.name, real, [_run_mode(exe, "vectors", vec), _run_mode(exe, "api")])

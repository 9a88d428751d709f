"""QPs collected from an NMPC design's closed loops, replayed through its generated qrqp (under AddressSanitizer).

The reference (design.rti) solves one box QP per Gauss-Newton iteration; `collect_qps`
records each QP it hands to the solver (h, g, lbx, ubx, lam_x0), `build_qp_replay`
compiles the design's generated ``<prefix>_casadi.c`` with harness/qp_replay.c (work
vectors of exactly the header's sizes, on the heap, one block per QP), and `replay`
runs a corpus through it. The answers are compared with the reference's bit for bit
(double: the generated C is CasADi's qrqp, operation for operation), and the
sanitizer's report, if any, is returned as a line.

A corpus file is a compressed ``.npz`` of stacked arrays, one row per QP (`write_corpus`,
`read_corpus`); `replay` with ``iw_extra`` = -1 gives qrqp CasADi's own integer work size,
one int less than the header's (codegen.casadi_c.WORK_MARGINS), which is how a test shows
that the replay sees the write the margin absorbs.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import tempfile
import time
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
from design.errors import RbsteerError
from design.rti import closed_loop

from .build import SANITIZE_FLAGS, find_compiler, link_program

__all__ = ["QP_KEYS", "RecordingSolver", "collect_qps", "write_corpus", "read_corpus", "build_qp_replay",
           "replay", "Replay", "corpus_replay", "same_answer", "FLOAT_UNIT", "float_agreement"]

#: The unit roundoff of IEEE single precision, 2^-24.
FLOAT_UNIT = 2.0 ** -24
#: The least scale `float_agreement` measures an answer's error against: FLT_MIN / u = 2^-102 (smaller numbers
#: are subnormal in float, with fewer than 24 bits).
SCALE_FLOOR = 2.0 ** -102

#: A QP's data, in the order qp_replay.c reads them.
QP_KEYS = ("h", "g", "lbx", "ubx", "lam_x0")


class RecordingSolver:
    """A QP solver (design.qp_process.QpSolver) that keeps a copy of every QP it is given."""

    def __init__(self, solver):
        self.solver = solver
        self.qps = []

    def solve(self, **data):
        self.qps.append({k: np.array(data[k], float) for k in QP_KEYS})
        return self.solver.solve(**data)

    def solve_dm(self, args: dict):
        """`design.qp_process.QpSolver.solve_dm`, kept as `solve` keeps it (the same arrays)."""
        self.qps.append({k: np.array(args[k].full() if isinstance(args[k], ca.DM) else args[k], float)
                         for k in QP_KEYS})
        return self.solver.solve_dm(args)


def collect_qps(low, starts, t_final: float, dt: float | None = None) -> list[dict]:
    """Every QP the reference solves in closed loop from each of ``starts`` for ``t_final`` seconds."""
    rec = RecordingSolver(low.solver)
    recording = dataclasses.replace(low, solver=rec)
    for x0 in starts:
        closed_loop(recording, x0, t_final, dt)
    return rec.qps


def write_corpus(path: str | Path, qps) -> None:
    np.savez_compressed(path, **{k: np.stack([q[k] for q in qps]) for k in QP_KEYS})


def read_corpus(path: str | Path) -> list[dict]:
    with np.load(path) as z:
        return [{k: z[k][i] for k in QP_KEYS} for i in range(len(z["g"]))]


def build_qp_replay(low, c_dir: Path, out: Path, sanitize: bool = True, cc: str | None = None,
                    opt: str = "-O0", real: str = "double") -> Path:
    """Compile the design's ``<prefix>_casadi.c`` in ``c_dir`` (strict flags) and qp_replay.c into ``out`` (a
    design whose QP solver is DAQP: qp_replay.c with the generated ``rbsteer_daqp.c`` included), in
    ``real`` (a precision the design is validated in: the QPs are read in double and rounded to it).

    -O0 by default: the sanitized build of the QP data's large function takes tens of seconds at -O2, and
    on x86-64 (no FMA without -march) the answers are the same bits at any level."""
    cc = cc or find_compiler()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    src = Path(str(resources.files("harness").joinpath("qp_replay.c")))
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", opt, "-g", f"-DRBSTEER_REAL={real}", f"-I{c_dir}",
              *(SANITIZE_FLAGS if sanitize else ())]
    if low.qp is None:  # DAQP: the generated rbsteer_daqp.c, included by the replay
        d = low.design
        defines = ["-DRBS_DAQP", f"-DRBS_NW={low.nw}", f"-DRBS_QP_TOL={float(d.qp_tol)!r}",
                   f"-DRBS_QP_MAX_ITER={d.qp_max_iter}"]
        return link_program(cc, common, [(src, defines)], out, sanitize)
    qp = low.qp.name()
    defines = [f"-DRBS_QP={qp}", *(f"-DRBS_SZ_{x}={qp}_SZ_{x}" for x in ("ARG", "RES", "IW", "W")),
               f'-DRBS_CASADI_HEADER="{low.prefix}_casadi.h"', f"-DRBS_NW={low.nw}"]
    units = [(Path(c_dir) / f"{low.prefix}_casadi.c", list(STRICT_FLAGS)), (src, defines)]
    return link_program(cc, common, units, out, sanitize)


@dataclasses.dataclass(frozen=True)
class Replay:
    """A replay's outcome: the program's exit code, the sanitizer's first report line ("" if none), and per
    QP answered (qrqp's return code, x, lam_x)."""

    returncode: int
    report: str
    answers: list

    @property
    def clean(self) -> bool:
        return self.returncode == 0 and not self.report


def _qp_text(q) -> str:
    vals = np.concatenate([np.asarray(q["h"], float).ravel(order="F")] + [np.asarray(q[k], float).ravel()
                                                                           for k in QP_KEYS[1:]])
    return " ".join(repr(float(v)) for v in vals)


def replay(exe: Path, qps, iw_extra: int = 0) -> Replay:
    """Run ``qps`` through the replay program ``exe``, in one process, with ``iw_extra`` ints added to the
    header's integer work size (-1: CasADi's own size for qrqp)."""
    text = "\n".join(_qp_text(q) for q in qps) + "\n"
    run = subprocess.run([str(exe), str(int(iw_extra))], input=text, capture_output=True, text=True, check=False,
                         env={"ASAN_OPTIONS": "detect_leaks=0", "PATH": "/usr/bin:/bin"})
    report = next((line.strip() for line in run.stderr.splitlines()
                   if re.search(r"ERROR: AddressSanitizer|runtime error:", line)), "")
    answers = []
    for line in run.stdout.splitlines():
        parts = line.split()
        vals = np.array([float(v) for v in parts[2:]])
        answers.append((int(parts[1]), vals[:len(vals) // 2], vals[len(vals) // 2:]))
    return Replay(run.returncode, report, answers)


def corpus_replay(design, starts: int = 40, t_final: float | None = None, seed: int = 0, spread=1.5) -> dict:
    """The long replay (`rbsteer bench`): the QPs of ``starts`` closed loops from states uniform in
    [-spread, spread]^nx (``spread`` a number or one per state; the design's x0 first), replayed under
    AddressSanitizer and compared bit for bit.

    Returns the figures: starts, QPs, the sanitizer's report ("" when clean), the answers that differ
    from the reference's, and the seconds spent collecting and replaying."""
    from codegen.generate import generate
    from codegen.lowering import c_prefix
    from design.rti import lower_nmpc

    low = lower_nmpc(design, c_prefix(design))
    rng = np.random.default_rng(seed)
    spread = np.asarray(spread, float)
    xs = [tuple(design.x0)] + [tuple(rng.uniform(-spread, spread, design.plant.nx)) for _ in range(starts - 1)]
    t0 = time.perf_counter()
    qps = collect_qps(low, xs, design.t_final if t_final is None else t_final)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        generate([design], Path(tmp) / "c")
        exe = build_qp_replay(low, Path(tmp) / "c", Path(tmp) / "obj" / "qp_replay")
        out = replay(exe, qps)
    t2 = time.perf_counter()
    differ = sum(1 for q, (flag, x, lam) in zip(qps, out.answers)
                 if not same_answer(low.solver.solve(**q), flag, x, lam))
    nonfinite = sum(1 for flag, x, lam in out.answers if flag == 0 and not np.all(np.isfinite(x)))
    return {"design": design.name, "solver": design.qp_solver, "starts": starts, "qps": len(qps),
            "answered": len(out.answers),
            "report": out.report, "returncode": out.returncode, "differ": differ, "success_nonfinite": nonfinite,
            "collect_s": t1 - t0, "replay_s": t2 - t1}


def same_answer(reference, flag, x, lam) -> bool:
    """The C's (return code, x, lam_x) and the reference's ``(sol, ok)`` alike, bit for bit. NaN equals NaN:
    qrqp can report success with a non-finite x (the reference and the C then refuse the step alike)."""
    sol, ok = reference
    return ((flag == 0) == ok and np.array_equal(x, sol["x"], equal_nan=True)
            and np.array_equal(lam, sol["lam_x"], equal_nan=True))


def float_agreement(design, starts: int = 1, seed: int = 0, spread: float = 1.5) -> dict:
    """Each QP of the design's closed loops (the reference run, then ``starts`` - 1 from states uniform in [-spread,
    spread]^nx) through its generated QP solver (qrqp or DAQP) built in float, against the double reference's
    answer (issue 19 §3).

    Where both solve and end on the same active set (the bounds with a nonzero multiplier), the float answer
    solves the same linear system on the free variables as the double one, H_FF dx_F = -(g_F + H_FA x_A), whose
    condition number is at most cond(H) (a principal submatrix's eigenvalues lie within H's). A backward-stable
    solve of it in a precision of unit roundoff u, on data rounded to that precision, is then off by at most
    about cond(H) u (1 + c n) relative, c a small constant of the factorisation: so the tolerance is stated as
    the ratio of the relative error to cond(H) u, which should be O(n), n the QP's size. Relative to the
    larger of |x| and the unconstrained minimiser's |H^-1 g| (inf-norms): DAQP solves the QP's dual in the
    variables of H's Cholesky factor R, x = R^-1 (u - v) with v = R^-T g, so its rounding is of the size of
    v's, not of x's, where the bounds cut a large step down to a small one; and at least `SCALE_FLOOR`, below
    which float's subnormals hold no u-relative digit (the data of a QP at rest reach 1e-46). A double answer outside
    its box by more than the design's ``qp_tol`` (qrqp's false "success", issue 19 §2) is no answer to agree
    with: counted apart. Returns: the QPs, those both solved, those on the same active set, the worst relative
    error there (inf-norm of the difference over the scale above), the worst ratio to cond(H) u, cond(H)
    max, the QPs where the active sets differ or one precision refused, and those outside."""
    from codegen.generate import generate
    from codegen.lowering import c_prefix
    from design.rti import lower_nmpc

    if "float" not in design.precisions:
        raise RbsteerError(f"design {design.name} is not validated in float: {design.precision_refusal('float')}")
    low = lower_nmpc(design, c_prefix(design))
    rng = np.random.default_rng(seed)
    xs = [tuple(design.x0)] + [tuple(rng.uniform(-spread, spread, design.plant.nx)) for _ in range(starts - 1)]
    qps = collect_qps(low, xs, design.t_final)
    with tempfile.TemporaryDirectory() as tmp:
        generate([design], Path(tmp) / "c")
        exe = build_qp_replay(low, Path(tmp) / "c", Path(tmp) / "obj" / "qp_float", sanitize=False, opt="-O2",
                              real="float")
        out = replay(exe, qps)
    if not out.clean:
        raise RbsteerError(f"the float QP replay of {design.name} failed: {out.report or out.returncode}")
    both = same = differ = outside = 0
    worst_rel = worst_ratio = cond_max = 0.0
    for q, (flag, x, lam) in zip(qps, out.answers):
        sol, ok = low.solver.solve(**q)
        h = np.asarray(q["h"], float).reshape(low.nw, low.nw)
        cond = float(np.linalg.cond(h))
        cond_max = max(cond_max, cond)
        if not (ok and flag == 0 and np.all(np.isfinite(x))):
            differ += ok != (flag == 0)
            continue
        both += 1
        xd, ld = np.asarray(sol["x"], float).ravel(), np.asarray(sol["lam_x"], float).ravel()
        lb, ub = np.asarray(q["lbx"], float).ravel(), np.asarray(q["ubx"], float).ravel()
        if max(float(np.max(lb - xd)), float(np.max(xd - ub))) > design.qp_tol:
            outside += 1  # qrqp's "success" outside its box (issue 19 §2): no answer to agree with
            continue
        if not np.array_equal(ld != 0, lam != 0):
            differ += 1
            continue
        same += 1
        scale = max(float(np.max(np.abs(xd))), float(np.max(np.abs(np.linalg.solve(h, q["g"])))), SCALE_FLOOR)
        rel = float(np.max(np.abs(x - xd)) / scale)
        worst_rel = max(worst_rel, rel)
        worst_ratio = max(worst_ratio, rel / (cond * FLOAT_UNIT))
    return {"design": design.name, "solver": design.qp_solver, "starts": starts, "qps": len(qps),
            "both_solved": both, "same_active_set": same,
            "differ": differ, "outside": outside, "worst_rel_error": worst_rel, "worst_ratio": worst_ratio,
            "cond_max": cond_max, "unit": FLOAT_UNIT, "n": low.nw}

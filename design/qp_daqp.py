"""The box QP of an NMPC design by DAQP, in Python through the C the generated controller compiles.

`DaqpSolver` solves  min 1/2 x' H x + g' x  s.t.  lbx <= x <= ubx  with DAQP 0.5.1 (a dual active-set
solver for embedded MPC, MIT licence; its sources in ``design/solvers/daqp``, unchanged) called through
``design/solvers/rbsteer_daqp.c``, the allocation-free wrapper that the generated C includes: the Python
reference and the C run the same solver code. The shared library is compiled once with the machine's C
compiler (``$CC``, else ``cc``) into the cache folder (`design.cache_folder`), keyed by the sources'
bytes and the compiler's version, or into a temporary folder when the cache is off.

>>> import numpy as np
>>> s = DaqpSolver(2, tol=1e-8, max_iter=100)
>>> sol, ok = s.solve(h=np.eye(2), g=np.array([-2.0, 0.5]), lbx=np.array([-1.0, -1.0]), ubx=np.array([1.0, 1.0]),
...                   lam_x0=np.zeros(2))
>>> ok, sol["x"].round(6).tolist(), sol["lam_x"].round(6).tolist()
(True, [1.0, -0.5], [1.0, 0.0])
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from . import cache_folder
from .errors import DesignError

__all__ = ["DAQP_VERSION", "DaqpSolver", "GENERATED_NAME", "PATCHES", "SOURCES", "amalgamation", "library"]

#: The DAQP release whose core sources design/solvers/daqp holds (the PyPI source distribution's csrc).
DAQP_VERSION = "0.5.1"
SOLVERS = Path(__file__).resolve().parent / "solvers"
#: The wrapper and DAQP's files it includes, in the order a digest reads them.
SOURCES = ("rbsteer_daqp.c", *(f"daqp/{f}" for f in (
    "daqp.c", "auxiliary.c", "factorization.c", "utils.c", "types.h", "constants.h", "daqp.h", "auxiliary.h",
    "factorization.h", "utils.h", "LICENSE")))

#: The one file of the solver the generated C includes (`amalgamation`).
GENERATED_NAME = "rbsteer_daqp.c"
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')


#: The one change the amalgamation makes to DAQP's sources, and why: (file, DAQP's text, rbsteer's text, reason).
#: Each must match exactly once; in double the cast changes nothing (the same bits).
PATCHES = (
    ("daqp/utils.c", "if(work->qp->H[disp] > 1e-12 || work->qp->H[disp] < -1e-12){",
     "if(work->qp->H[disp] > (c_float)1e-12 || work->qp->H[disp] < -(c_float)1e-12){ /* rbsteer: (c_float) */",
     "update_Rinv's test whether H is diagonal compares with the double constants +-1e-12: in a float build it "
     "promotes H's entries to double, which a single-precision FPU does in software (__aeabi_f2d, "
     "__aeabi_dcmpgt)"),
)


def amalgamation(banner: str = "") -> str:
    """rbsteer_daqp.c with the DAQP files it includes written into it, each once, in the order the preprocessor
    meets them (a header's second inclusion is skipped: its guard would skip it): one file, which the generated
    C includes and the Python reference compiles. DAQP's text is unchanged but for `PATCHES`, each marked where
    it is made. ``banner`` (a C comment) goes first."""
    seen = set()
    patches = {}
    for name, old, new, _ in PATCHES:
        patches.setdefault((SOLVERS / name).resolve(), []).append((old, new))

    def inline(path: Path, out: list) -> None:
        text = path.read_text(encoding="utf-8")
        for old, new in patches.get(path.resolve(), ()):
            if text.count(old) != 1:
                raise RuntimeError(f"the DAQP patch of {path.name} matches {text.count(old)} times, not once")
            text = text.replace(old, new)
        for line in text.splitlines():
            m = _INCLUDE.match(line)
            target = (path.parent / m.group(1)).resolve() if m else None
            if target is None or not target.is_file() or SOLVERS not in target.parents:
                out.append(line)
                continue
            if target in seen:
                continue
            seen.add(target)
            rel = target.relative_to(SOLVERS).as_posix()
            changed = " (one line marked rbsteer: `design.qp_daqp.PATCHES`)" if target in patches else ", unchanged"
            out.append(f"/* ---- {rel}: DAQP {DAQP_VERSION}{changed} ---- */")
            inline(target, out)
            out.append(f"/* ---- end of {rel} ---- */")

    lines = [banner] if banner else []
    licence = (SOLVERS / "daqp" / "LICENSE").read_text(encoding="utf-8").strip().splitlines()
    lines += [f"/* DAQP {DAQP_VERSION}'s licence (the MIT licence, as daqp/LICENSE holds it):", " *"]
    lines += [f" * {t}".rstrip() for t in licence] + [" */"]
    inline(SOLVERS / "rbsteer_daqp.c", lines)
    return "\n".join(lines) + "\n"


_UNIT = """#define RBSTEER_REAL double
#define RBSTEER_DAQP_PREFIX rbsteer_py
#include "rbsteer_daqp.c"
int rbsteer_py_box(int n, double *h, double *g, double *lb, double *ub, const double *lam0, double tol,
                   int iter_limit, double *x, double *lam, int *iterations);
int rbsteer_py_box(int n, double *h, double *g, double *lb, double *ub, const double *lam0, double tol,
                   int iter_limit, double *x, double *lam, int *iterations)
{
    double rw[RBSTEER_DAQP_NREAL(RBSTEER_PY_NMAX)];
    int iw[RBSTEER_DAQP_NINT(RBSTEER_PY_NMAX)];
    if ((n < 1) || (n > RBSTEER_PY_NMAX)) {
        return -100;
    }
    return rbsteer_daqp_box(n, h, g, lb, ub, lam0, tol, iter_limit, x, lam, iterations, rw, iw);
}
"""
#: The largest QP the Python library takes (its work arrays are on the stack, as the C's are).
NMAX = 128


def _compiler() -> str:
    cc = os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise DesignError(f"DAQP, the QP solver of this NMPC design, is compiled from its C sources, and no C "
                          f"compiler was found ({cc!r}; set CC to one)")
    return cc


def _digest(cc: str) -> str:
    h = hashlib.sha256(_UNIT.encode() + repr(PATCHES).encode())
    for name in SOURCES:
        h.update(name.encode())
        h.update((SOLVERS / name).read_bytes())
    h.update(subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.encode())
    return h.hexdigest()[:20]


@cache
def library() -> ctypes.CDLL:
    """The shared library of the wrapper (double), compiled on first use."""
    cc = _compiler()
    key = _digest(cc)
    if cache_folder.enabled():
        folder = cache_folder.cache_dir() / "daqp"
    else:  # this process's own, removed when it ends (the loaded library stays mapped)
        folder = Path(tempfile.mkdtemp(prefix="rbsteer-daqp-"))
        atexit.register(shutil.rmtree, folder, True)
    so = folder / f"rbsteer_daqp_{key}.so"
    if not so.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src = Path(tmp) / "unit.c"
            src.write_text(_UNIT)
            (Path(tmp) / GENERATED_NAME).write_text(amalgamation())
            out = Path(tmp) / so.name
            cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", f"-DRBSTEER_PY_NMAX={NMAX}",
                   str(src), "-lm", "-o", str(out)]
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode != 0:
                raise DesignError(f"compiling DAQP for the NMPC reference failed ({' '.join(cmd)}):\n"
                                  f"{run.stderr.strip()}")
            os.replace(out, so)  # whole or not at all: another process may be compiling the same
    lib = ctypes.CDLL(str(so))
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    lib.rbsteer_py_box.argtypes = [ctypes.c_int, dp, dp, dp, dp, dp, ctypes.c_double, ctypes.c_int, dp, dp, ip]
    lib.rbsteer_py_box.restype = ctypes.c_int
    return lib


def _arr(v, n: int) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(v.full() if isinstance(v, ca.DM) else v, dtype=np.float64).reshape(-1))
    if a.size != n:
        raise ValueError(f"a QP input of {a.size} elements, expected {n}")
    return a


class DaqpSolver:
    """DAQP on the box QP of ``n`` variables, with primal tolerance ``tol`` and at most ``max_iter``
    iterations: the same interface as `design.qp_process.QpSolver` (``solve`` on arrays, ``solve_dm`` on
    CasADi values; success is DAQP's exit flag 1, optimal). ``last_flag`` and ``last_iterations`` are the
    last solve's."""

    def __init__(self, n: int, tol: float, max_iter: int):
        if not 1 <= n <= NMAX:
            raise ValueError(f"DaqpSolver takes 1 to {NMAX} variables, not {n}")
        self.n, self.tol, self.max_iter = n, float(tol), int(max_iter)
        self.last_flag, self.last_iterations = 0, 0

    def _call(self, h, g, lbx, ubx, lam_x0):
        n = self.n
        h = _arr(h, n * n)
        g, lb, ub = _arr(g, n), _arr(lbx, n), _arr(ubx, n)
        lam0 = _arr(lam_x0, n) if lam_x0 is not None else np.zeros(n)
        x, lam = np.zeros(n), np.zeros(n)
        it = ctypes.c_int(0)
        dp = ctypes.POINTER(ctypes.c_double)
        flag = library().rbsteer_py_box(n, *(a.ctypes.data_as(dp) for a in (h, g, lb, ub, lam0)), self.tol,
                                        self.max_iter, x.ctypes.data_as(dp), lam.ctypes.data_as(dp),
                                        ctypes.byref(it))
        self.last_flag, self.last_iterations = int(flag), int(it.value)
        return x, lam, flag == 1

    def solve(self, **data) -> tuple[dict, bool]:
        """({"x": ..., "lam_x": ...}, success) of one QP; ``data``: h (n x n), g, lbx, ubx, lam_x0."""
        x, lam, ok = self._call(data["h"], data["g"], data["lbx"], data["ubx"], data.get("lam_x0"))
        return {"x": x, "lam_x": lam}, ok

    def solve_dm(self, args: dict) -> tuple[dict, bool]:
        """`solve` on CasADi values, its answers as DM."""
        x, lam, ok = self._call(args["h"], args["g"], args["lbx"], args["ubx"], args.get("lam_x0"))
        return {"x": ca.DM(x), "lam_x": ca.DM(lam)}, ok

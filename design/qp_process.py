"""CasADi's QP solver run in a child process, so that a memory error in it cannot take the caller down.

CasADi 3.8.2's ``qrqp`` can write one element past the integer work vector that
CasADi itself allocates for it (``casadi_qrqp_dual_breakpoints``: up to nz + 1
breakpoints in a list of nz; docs/findings.md). The generated C gets the
missing element (codegen.casadi_c.WORK_MARGINS); CasADi's virtual machine does
not: ``Function.call`` allocates exactly ``sz_iw()`` ints, and the stray write
lands on the heap's next chunk, which glibc detects later, anywhere, as an abort
(``munmap_chunk(): invalid pointer``, exit 134).

The reference (design.rti) therefore solves its QPs here: the same CasADi Function,
called in a forked child with the same inputs, so the answers are bit-identical to
an in-process call, and a write past the child's buffer corrupts the child only.
If the child dies (glibc aborting on a heap an earlier QP corrupted), `QpSolver.solve`
asks a fresh child again; if that one dies on the same QP it raises `SolverCrash`
(one line, an `RbsteerError`) instead of the command aborting. A child that survives
its own corruption is ended with ``os._exit`` and never frees what it corrupted.

Examples
--------
>>> import casadi as ca, numpy as np
>>> qp = ca.conic("q", "qrqp", {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity(0, 1)},
...               {"print_iter": False, "print_header": False, "print_info": False})
>>> sol, ok = QpSolver(qp).solve(h=np.eye(1), g=np.array([-1.0]), lbx=np.array([0.0]), ubx=np.array([0.5]))
>>> ok, float(sol["x"][0])
(True, 0.5)
"""

from __future__ import annotations

import multiprocessing
import os
import weakref

import numpy as np

from .errors import RbsteerError

__all__ = ["QpSolver", "SolverCrash"]


class SolverCrash(RbsteerError):
    """The QP solver's process died (a memory error in CasADi's solver, not a failed QP)."""


def _serve(fn, conn, other) -> None:
    """The child: solve each QP received, answer (x, lam_x, success); end without teardown at EOF.
    ``other`` is the parent's end, inherited by the fork: closed, so that the parent's close is an EOF here."""
    import faulthandler

    import casadi as ca

    other.close()
    faulthandler.disable()  # an abort here is reported by the parent, without the child's traceback
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)  # glibc's heap-corruption message is the parent's to report, as one line
    while True:
        try:
            data = conn.recv()
        except EOFError:
            os._exit(0)
        try:
            sol = fn(**{k: ca.DM(v) for k, v in data.items()})
        except Exception as exc:  # CasADi refusing the call: the caller's error, as in-process
            conn.send(f"{type(exc).__name__}: {exc}")
            continue
        conn.send((np.asarray(sol["x"].full()).ravel(), np.asarray(sol["lam_x"].full()).ravel(),
                   bool(fn.stats()["success"])))


def _close(conn, proc, owner: int) -> None:
    """End a child: it holds nothing to save, and a later fork may hold its pipe open (so no EOF would come).
    Only its ``owner`` process ends it: a forked copy of the solver leaves its creator's child alone."""
    if os.getpid() != owner:
        return
    conn.close()
    proc.kill()
    proc.join()


class QpSolver:
    """A CasADi conic Function ``fn`` (inputs by name; outputs ``x``, ``lam_x``; ``stats()["success"]``),
    called in a child process forked on the first `solve`.

    A copy of the solver in a process forked from its creator (`design.parallel`'s workers) starts a
    child of its own: the creator's pipe is the creator's, and two processes talking on it would take
    each other's answers."""

    def __init__(self, fn):
        self.fn = fn
        self._conn = None
        self._proc = None
        self._owner = os.getpid()

    def _start(self) -> None:
        ctx = multiprocessing.get_context("fork")  # the child inherits fn: nothing to pickle or import
        parent, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(self.fn, child, parent), daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent
        self._owner = os.getpid()
        weakref.finalize(self, _close, parent, self._proc, self._owner)

    def solve(self, **data) -> tuple[dict, bool]:
        """({"x": ..., "lam_x": ...}, success) of one QP, ``data`` the conic's inputs as arrays.

        A child that dies is replaced and the QP asked again once: glibc may abort on the heap an
        earlier QP corrupted, and a call keeps no state from the one before, so a fresh child's
        answer is the answer.

        Raises
        ------
        SolverCrash
            When a fresh child dies on this QP too (its exit signal named).
        """
        data = {k: np.asarray(v, float) for k, v in data.items()}
        if self._owner != os.getpid():  # forked: the child and its pipe belong to the creator
            self._conn = self._proc = None
        for _ in range(2):  # the QP, and once more in a fresh child
            if self._proc is None or not self._proc.is_alive():
                self._start()
            try:
                self._conn.send(data)
                answer = self._conn.recv()
                if isinstance(answer, str):
                    raise RuntimeError(f"{self.fn.name()}: {answer}")
                x, lam_x, ok = answer
                return {"x": x, "lam_x": lam_x}, ok
            except (EOFError, OSError):
                self._proc.join(timeout=5)
                code = self._proc.exitcode
                self._proc = None
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        raise SolverCrash(f"CasADi's QP solver {self.fn.name()} died ({how}) on a QP, twice: a memory error in "
                          "the solver, not a refused QP (CasADi 3.8.2's qrqp, see docs/findings.md)")

"""CasADi's QP solver for the Python reference, with the integer work its algorithm can write.

CasADi 3.8.2's ``qrqp`` can write one element past the integer work vector that
CasADi itself sizes for it (``casadi_qrqp_dual_breakpoints``: up to nz + 1
breakpoints in a list of nz; docs/findings.md). Called directly, CasADi's virtual
machine allocates exactly ``sz_iw()`` ints and the stray write lands on the heap's
next chunk, which glibc detects later, anywhere, as an abort (``munmap_chunk():
invalid pointer``, exit 134). The generated C gets the missing element
(`codegen.casadi_c.WORK_MARGINS`, from `IW_MARGINS` here); so does the reference:

`QpSolver` calls the conic inside a Function whose integer work is larger by the
margin. An MX Function evaluates all its nodes on one integer work vector, as large
as its largest node's (CasADi adds no node's size to another's: the wrapper's
``sz_iw()`` is the largest, not the sum), so it is enough that one node needs the
margin more: a branch that is never taken (a Switch on an input that is always 0)
holding a conic of the same plugin with as many more variables as it takes. The
conic's arithmetic, inputs and answers are its own, bit-identical to a direct call;
its stray element lands in the wrapper's own scratch. `tests/test_qrqp_bound.py`
runs the reproducer in process under valgrind both ways: an invalid write of 8 bytes
past a block of 840 direct, none through `QpSolver`.

Examples
--------
>>> import casadi as ca, numpy as np
>>> qp = ca.conic("q", "qrqp", {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity(0, 1)},
...               {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False})
>>> solver = QpSolver(qp)
>>> solver.padded.sz_iw() >= qp.sz_iw() + 1
True
>>> sol, ok = solver.solve(h=np.eye(1), g=np.array([-1.0]), lbx=np.array([0.0]), ubx=np.array([0.5]))
>>> ok, float(sol["x"][0])
(True, 0.5)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .errors import DesignError

__all__ = ["IW_MARGINS", "QpSolver", "padded_conic"]

#: CasADi conic class -> (ints its algorithm can write past the integer work CasADi sizes for it, why).
IW_MARGINS = {"Qrqp": (1, "CasADi 3.8.2's qrqp_dual_breakpoints can write iw[nz] (docs/findings.md)")}


def padded_conic(fn: ca.Function, extra: int) -> ca.Function:
    """``fn`` (a CasADi conic) inside a Function with the same inputs and outputs, ``x`` and ``lam_x``,
    whose integer work is at least ``fn.sz_iw() + extra``.

    Raises
    ------
    DesignError
        When no padding branch of ``fn``'s plugin reaches the size (not seen: each variable adds
        integer work to qrqp's).
    """
    names = fn.name_in()
    ins = [ca.MX.sym(k, fn.sparsity_in(k)) for k in names]
    sol = fn.call(dict(zip(names, ins)))
    if extra <= 0:
        return ca.Function(f"{fn.name()}_padded", ins, [sol["x"], sol["lam_x"]], names, ["x", "lam_x"])
    need, nz = fn.sz_iw() + extra, fn.sparsity_in("g").numel()
    never = ca.MX.sym("never")  # always 0: the padding branch is never evaluated
    for more in range(1, 65):
        pad = ca.conic(f"{fn.name()}_pad", fn.class_name().lower(),
                       {"h": ca.Sparsity.dense(nz + more, nz + more), "a": ca.Sparsity(0, nz + more)},
                       {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False})
        if pad.sz_iw() >= need:
            break
    else:
        raise DesignError(f"no padding of {fn.name()}'s integer work by {extra} found")
    idle = ca.if_else(never, pad(h=ca.MX.eye(nz + more))["x"][0], 0, True)
    out = ca.Function(f"{fn.name()}_padded", ins + [never], [sol["x"], sol["lam_x"], idle],
                      names + ["never"], ["x", "lam_x", "idle"])
    if out.sz_iw() < need:
        raise DesignError(f"{out.name()} has {out.sz_iw()} ints of work, {need} needed")
    return out


class QpSolver:
    """A CasADi conic Function ``fn`` (inputs by name; outputs ``x``, ``lam_x``; ``error_on_fail`` false),
    called in process with the integer work its plugin's margin (`IW_MARGINS`) asks for."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.margin = IW_MARGINS.get(fn.class_name(), (0, ""))[0]
        self.padded = padded_conic(fn, self.margin)

    def solve(self, **data) -> tuple[dict, bool]:
        """({"x": ..., "lam_x": ...}, success) of one QP, ``data`` the conic's inputs as arrays; success
        is the conic's own (``stats()["success"]``, which the wrapper reports as its node's)."""
        sol, ok = self.solve_dm({k: ca.DM(np.asarray(v, float)) for k, v in data.items()})
        return {"x": np.asarray(sol["x"].full()).ravel(), "lam_x": np.asarray(sol["lam_x"].full()).ravel()}, ok

    def solve_dm(self, args: dict) -> tuple[dict, bool]:
        """`solve` on the conic's inputs as CasADi values (DM, or what CasADi takes for one), its answers as
        DM: the same call without the conversions (the real-time iteration's reference calls it every QP)."""
        if self.margin > 0:
            args = dict(args, never=0)
        sol = self.padded.call(args)
        return sol, bool(self.padded.stats()["success"])

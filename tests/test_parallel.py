"""Designs verified on several cores (design.parallel): the same claims, in the same order, as one by one."""

from __future__ import annotations

import os

import casadi as ca
import numpy as np
import pytest

from design.parallel import ordered_map
from design.qp_process import QpSolver
from design.report import to_json
from design.verify import verify


def test_ordered_map_keeps_the_order_and_raises_as_serial():
    assert ordered_map([lambda i=i: (i, os.getpid()) for i in range(5)], jobs=2)[3][0] == 3
    with pytest.raises(ZeroDivisionError):
        ordered_map([lambda: 1, lambda: 1 / 0], jobs=2)


def test_parallel_verify_prints_what_the_serial_run_prints(builtin_ledger, builtin_designs):
    """Every built-in (the NMPC designs' claims solve QPs in a child process of each worker)."""
    assert to_json(verify(builtin_designs, use_cache=False, jobs=2)) == to_json(builtin_ledger)


def _qp():
    return ca.conic("q", "qrqp", {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity(0, 1)},
                    {"print_iter": False, "print_header": False, "print_info": False})


def test_a_forked_copy_of_a_qp_solver_starts_its_own_child():
    solver = QpSolver(_qp())
    qp = {"h": np.eye(1), "lbx": np.array([0.0]), "ubx": np.array([0.5])}
    assert solver.solve(g=np.array([-1.0]), **qp)[0]["x"][0] == 0.5  # the creator's child is running
    creators = solver._proc
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the copy: its answers must be its own, and the creator's child must survive it
        try:
            x = solver.solve(g=np.array([-0.25]), **qp)[0]["x"][0]
            os.write(write, b"ok" if x == 0.25 and solver._proc is not creators else b"shared")
        finally:
            os._exit(0)
    os.close(write)
    os.waitpid(pid, 0)
    assert os.read(read, 16) == b"ok"
    assert creators.is_alive() and solver._proc is creators
    assert solver.solve(g=np.array([-2.0]), **qp)[0]["x"][0] == 0.5

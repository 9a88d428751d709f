"""Designs verified on several cores (design.parallel): the same claims, in the same order, as one by one."""

from __future__ import annotations

import os

import pytest

from design.parallel import ordered_map
from design.report import to_json
from design.verify import verify


def test_ordered_map_keeps_the_order_and_raises_as_serial():
    assert ordered_map([lambda i=i: (i, os.getpid()) for i in range(5)], jobs=2)[3][0] == 3
    with pytest.raises(ZeroDivisionError):
        ordered_map([lambda: 1, lambda: 1 / 0], jobs=2)


def test_parallel_verify_prints_what_the_serial_run_prints(builtin_ledger, builtin_designs):
    """Every built-in (the NMPC designs' claims solve QPs in each worker)."""
    assert to_json(verify(builtin_designs, use_cache=False, jobs=2)) == to_json(builtin_ledger)

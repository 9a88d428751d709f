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


def _started_after(seconds):
    import time

    t = time.monotonic()
    time.sleep(seconds)
    return t


def test_the_costliest_callables_start_first_and_come_back_in_order():
    """Two workers, three callables of 0.3 s: the two said to cost most start at once, the cheapest when a worker
    is free (CLOCK_MONOTONIC is one clock for every process)."""
    starts = ordered_map([lambda: _started_after(0.3)] * 3, jobs=2, costs=[1.0, 5.0, 3.0])
    assert starts[0] >= max(starts[1], starts[2]) + 0.25


def test_keys_lookups_and_decisions_run_in_the_workers(tmp_path, monkeypatch):
    """verify over two workers keeps every set of claims under its key (computed in the worker that decided it),
    and a second run reads them all back."""
    from design.library import builtin

    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "verdicts"))
    designs = [builtin("paper-adaptive-robust"), builtin("adaptive-steering")]
    first, again = {}, {}
    claims = verify(designs, jobs=2, counts=first)
    assert first == {"cached": 0, "decided": 2} and len(list((tmp_path / "verdicts").glob("*.json"))) == 2
    assert to_json(verify(designs, jobs=2, counts=again)) == to_json(claims) and again == {"cached": 2, "decided": 0}

"""An ordered map over the machine's cores in forked processes, for work whose callables cannot be pickled.

`rbsteer verify` decides each design's claims in its own process: the callables are a
design's closures (a user's design file holds lambdas), so the workers are forked and
inherit them, and only the results (lists of `design.claim.Claim`) travel back by pickle.
``RBSTEER_JOBS`` caps the workers (``1``: in this process, in order); the default is one
a core this process may run on. Results come back in the order of the callables whatever
the order they finish in, so a parallel run prints what a serial run prints.

Examples
--------
>>> ordered_map([lambda: 1, lambda: 2, lambda: 3], jobs=2)
[1, 2, 3]
>>> ordered_map([lambda: 1, lambda: 2, lambda: 3], jobs=2, costs=[1, 5, 2])   # started 2, 3, 1
[1, 2, 3]
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

__all__ = ["jobs", "ordered_map"]

#: The callables of the map under way, inherited by the forked workers (never pickled).
_WORK: list = []


def jobs() -> int:
    """Workers to use: ``RBSTEER_JOBS`` when set (at least 1), else the cores this process may run on."""
    text = os.environ.get("RBSTEER_JOBS", "").strip()
    if text:
        try:
            return max(1, int(text))
        except ValueError:
            pass
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _call(i: int):
    return _WORK[i]()


def ordered_map(fns, jobs: int | None = None, costs=None) -> list:
    """``[f() for f in fns]``, on up to ``jobs`` forked workers (default `jobs()`); serial for one.

    ``costs`` (one number a callable, optional): how long each is expected to take, relative to the
    others; the longest are started first (so that a long one started last does not leave the other
    cores idle at the end), the results still in the order of ``fns``. An exception in a callable is
    raised here, as a serial run would raise it. Without ``fork`` (not POSIX) the map runs serially.
    """
    global _WORK
    fns = list(fns)
    n = min(len(fns), jobs or globals()["jobs"]())
    if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [f() for f in fns]
    order = list(range(len(fns)))
    if costs is not None:
        costs = list(costs)
        order.sort(key=lambda i: -costs[i])
    _WORK = fns
    try:
        # not multiprocessing.Pool: its workers are daemons, which may not start processes of their own
        with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork")) as pool:
            done = dict(zip(order, pool.map(_call, order)))
        return [done[i] for i in range(len(fns))]
    finally:
        _WORK = []

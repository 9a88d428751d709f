"""Campaign runs as Dask tasks: batches of runs on a LocalCluster started here, or on a running scheduler's workers.

Each task is a batch of runs (`batch_size`: long enough that scheduling costs little beside
the compute, short enough that each worker gets several). A worker builds the compiled
campaign library once per process (`_runner`, keyed on the campaign's setup) in its own
local directory, which Dask removes with the worker. A run's result depends only on the
run (its x(0), body and noise seed, drawn on the client by `rbsteer.campaign.draw_runs`),
so the batches may finish in any order, and on any worker: the results are put back in run
order. A worker lost mid-campaign loses only the batches it held; the scheduler gives them
to another worker (a task that has killed ``distributed.scheduler.allowed-failures`` workers,
3 by default, is given up on, and the campaign with it).
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import math
import os
import pickle
import signal
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from design.errors import RbsteerError

__all__ = ["DaskRun", "batch_size", "connect", "run_on_dask", "dask_setup", "BATCH_SECONDS", "SAMPLE_SECONDS"]

#: A batch is sized to take about this long (s) on one core ...
BATCH_SECONDS = 0.5
#: ... estimated from this cost of one sample in C (s; about what this machine measures, see docs/performance.md).
SAMPLE_SECONDS = 250e-9
#: and each worker gets at least this many batches, so that none waits long for the last.
BATCHES_PER_WORKER = 4

#: How long (s) to keep trying to reach --scheduler.
CONNECT_TIMEOUT = 20.0
#: How long (s) the LocalCluster's workers get to stop after a Ctrl-C.
CLOSE_TIMEOUT = 3.0

_RUNNERS: dict = {}  # in a worker process: setup key -> CompiledRunner


@dataclass
class DaskRun:
    """What the campaign's tasks did: results in run order and how the time went."""

    raw: list
    seconds: float  # wall time from the first batch submitted to the last result
    workers: int
    batches: int
    batch_runs: int
    compute_seconds: float  # sum over batches of the time spent running (the build excluded)
    build_seconds: float  # sum of the workers' builds of the compiled library (before the clock, and in batches)
    pids: list = field(default_factory=list)  # the worker process of each batch, in batch order
    batch_build_seconds: float = 0.0  # the builds inside batches (a new worker's), within the wall time

    @property
    def overhead(self) -> float:
        """(wall x workers - compute - builds in batches) / (wall x workers): the share of the workers' time
        spent neither running nor building (scheduling, moving data, waiting for the last batch)."""
        total = self.seconds * self.workers
        return (total - self.compute_seconds - self.batch_build_seconds) / total if total > 0 else 0.0


def batch_size(samples: int, steps: int, workers: int) -> int:
    """Runs a task: about `BATCH_SECONDS` of compute, and at least `BATCHES_PER_WORKER` tasks a worker."""
    by_time = math.ceil(BATCH_SECONDS / max(steps * SAMPLE_SECONDS, 1e-9))
    by_balance = math.ceil(samples / (BATCHES_PER_WORKER * max(workers, 1)))
    return max(1, min(by_time, by_balance))


def dask_setup(worker=None) -> None:
    """Dask preload hook, run in each LocalCluster worker process: Ctrl-C is the command's to handle.

    The terminal sends SIGINT to every process of the command; the command then closes the
    cluster, which ends the workers. `connect` starts them with SIGINT blocked; this keeps a
    worker deaf to it should anything in it unblock it (else it would print its own traceback).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None):
    """A Dask Client: to ``scheduler`` (``tcp://HOST:PORT``), or to a LocalCluster of ``workers`` processes
    (default: one a core) started here, one thread each, its dashboard on a free port and its logs quiet
    (a task's error reaches the command, which reports it in one line); closed on every way out."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:  # ValueError: not an address
            raise RbsteerError(f"--scheduler {scheduler}: cannot reach it ({exc})") from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    # SIGINT blocked while the cluster starts: its event loop's thread, and every worker process it starts
    # (then or later, to replace a lost one), keep it blocked; a Ctrl-C now waits, and comes when unblocked.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.CRITICAL, preload=["rbsteer.campaign_dask"])
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    interrupted = False
    try:
        with Client(cluster) as client:
            yield client
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        try:  # Ctrl-C: end the workers soon, not after their graceful close
            cluster.close(timeout=CLOSE_TIMEOUT if interrupted else None)
        except TimeoutError:
            pass  # the workers' processes end with this one


def _setup_key(setup) -> str:
    """Names the compiled library a setup needs (equal pickles: the same setup; unequal: rebuild)."""
    import cloudpickle

    return hashlib.sha256(cloudpickle.dumps(setup, protocol=pickle.HIGHEST_PROTOCOL)).hexdigest()[:16]


def _runner(key: str, setup):
    """This process's compiled library for ``setup``, built on first use."""
    runner = _RUNNERS.get(key)
    if runner is None:
        from harness.compiled import build_runner

        try:
            from dask.distributed import get_worker

            where = get_worker().local_directory  # removed by Dask with the worker
        except ValueError:  # not in a worker
            where = None
        runner = _RUNNERS[key] = build_runner(setup, Path(tempfile.mkdtemp(prefix=f"rbsteer-{key}-", dir=where)))
    return runner


def _build(key: str, setup) -> float:
    """Build this worker's library for ``setup`` now (if it has none); the seconds it took."""
    t0 = time.perf_counter()
    _runner(key, setup)
    return time.perf_counter() - t0


def _batch(key: str, setup, runs) -> dict:
    """One task: ``runs`` through the compiled library, with the time it took and where."""
    t0 = time.perf_counter()
    runner = _runner(key, setup)
    t1 = time.perf_counter()
    raw = runner.batch(runs)
    return {"first": runs[0].index, "raw": raw, "seconds": time.perf_counter() - t1, "build": t1 - t0,
            "pid": os.getpid()}


def _identity(value):
    return value


def run_on_dask(client, setup, runs, steps: int, batch: int | None = None, on_batch=None) -> DaskRun:
    """``runs`` as tasks on ``client``'s workers, ``batch`` runs a task (default `batch_size`).

    Every worker there is builds its library first (``client.run``), before the clock starts; a
    worker that joins, or replaces a lost one, builds in its first batch. ``on_batch(done, total)``
    is called on this side after each batch, as results come in.
    """
    from dask.distributed import as_completed
    from distributed import KilledWorker

    workers = max(1, len(client.nthreads()))
    batch = batch or batch_size(len(runs), steps, workers)
    key = _setup_key(setup)
    built = sum(client.run(_build, key, setup).values())
    # The setup as a task's result: each worker fetches it once, and Dask can make it again if its holders die.
    setup_f = client.submit(_identity, setup, key=f"rbsteer-setup-{key}", pure=False)
    blocks = [runs[i:i + batch] for i in range(0, len(runs), batch)]
    t0 = time.perf_counter()
    futures = [client.submit(_batch, key, setup_f, b, key=f"rbsteer-batch-{key}-{b[0].index}", pure=False)
               for b in blocks]
    by_first, done = {}, 0
    for fut in as_completed(futures):
        try:
            res = fut.result()
        except KilledWorker as exc:
            raise RbsteerError(f"Dask gave up on a batch of runs: it was on workers that died ({exc})") from None
        by_first[res["first"]] = res
        done += len(res["raw"])
        if on_batch is not None:
            on_batch(done, len(runs))
    seconds = time.perf_counter() - t0
    del setup_f
    ordered = [by_first[b[0].index] for b in blocks]
    in_batches = sum(res["build"] for res in ordered)
    return DaskRun([r for res in ordered for r in res["raw"]], seconds, workers, len(blocks), batch,
                   sum(res["seconds"] for res in ordered), built + in_batches, [res["pid"] for res in ordered],
                   in_batches)

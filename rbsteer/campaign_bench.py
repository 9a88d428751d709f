"""Campaign throughput: compiled runs (serial and on Dask) beside the CasADi reference, same runs, one process.

    rbsteer bench [--campaign-runs N] [--campaign-repeats R] [--design NAME ...]
    python -m rbsteer.campaign_bench [--samples N] [--repeats R] [--design NAME ...]

Runs of 20 s at 1 ms, under the issue's world (body spread 0.1, noise 1e-3, tau_max
50 N m, delay 1) and without it. Per row, interleaved repeat by repeat so that the
machine's load falls on every column alike: the C path on one thread (runs/s on one
core), the CasADi reference on one thread (on a quarter of the runs: it is ten times
slower), and the C path as Dask tasks on a LocalCluster of one worker a core (its
runs/s in all and per worker, and the share of the workers' time spent neither running
nor building). Every Dask worker builds its library before a campaign's clock starts
(`rbsteer.campaign_dask.run_on_dask`). Medians of the repeats. A benchmark, not a
test: no timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import os
import statistics
from dataclasses import asdict, dataclass

from design.library import builtin

from . import progress
from .campaign import run_campaign

__all__ = ["CampaignBenchRow", "bench_campaigns", "format_rows", "main", "WORLD", "DESIGNS", "TARGET"]

WORLD = dict(body_spread=0.1, noise=1e-3, tau_max=50.0, delay=1)
#: The designs issue 12 measures.
DESIGNS = ("smooth-steering", "paper-adaptive")
#: Runs per second per core that the compiled path is to reach (issue 12).
TARGET = 250.0


@dataclass
class CampaignBenchRow:
    design: str
    world: str
    samples: int
    c_runs_per_s: float  # one thread: per core
    c_runs: list
    casadi_runs_per_s: float  # one thread
    casadi_runs: list
    dask_runs_per_s: float  # in all
    dask_runs: list
    dask_workers: int
    dask_overhead: float  # median share of the workers' time spent neither running nor building

    @property
    def dask_per_core(self) -> float:
        return self.dask_runs_per_s / self.dask_workers


def bench_campaigns(names=DESIGNS, samples: int = 200, repeats: int = 3, workers: int | None = None,
                    casadi_samples: int | None = None) -> list[CampaignBenchRow]:
    """The table's rows: for each design and world, C on one thread, CasADi on one thread, C on Dask."""
    from .campaign_dask import connect

    casadi_samples = casadi_samples or max(1, samples // 4)
    rows = []
    with connect(workers=workers or os.cpu_count() or 1) as client:
        for name in names:
            d = builtin(name)
            for world in (False, True):
                kw = dict(t_final=20.0, dt=1e-3, **(WORLD if world else {}))
                n_workers = len(client.nthreads())
                c, ref, dask, over = [], [], [], []
                for rep in range(repeats):
                    progress.step(f"campaign: {name}, {'issue' if world else 'ideal'} world, repeat {rep + 1} "
                                  f"of {repeats}")
                    c.append(run_campaign(d, samples=samples, seed=rep, threads=1, **kw).runs_per_second)
                    ref.append(run_campaign(d, samples=casadi_samples, seed=rep, threads=1, backend="casadi",
                                            **kw).runs_per_second)
                    r = run_campaign(d, samples=samples, seed=rep, client=client, **kw)
                    dask.append(r.runs_per_second)
                    over.append(r.extra["overhead"])
                rows.append(CampaignBenchRow(name, "issue" if world else "ideal", samples, statistics.median(c), c,
                                             statistics.median(ref), ref, statistics.median(dask), dask, n_workers,
                                             statistics.median(over)))
    return rows


def format_rows(rows: list[CampaignBenchRow]) -> str:
    """The campaign table, for a terminal."""
    if not rows:
        return ""
    r0 = rows[0]
    lines = [f"campaign throughput: runs of 20 s at 1 ms, {r0.samples} runs a repeat (CasADi a quarter), median of "
             f"{len(r0.c_runs)} repeats; 'issue': body spread 0.1, noise 1e-3, 50 N m, delay 1",
             f"  {'design':<17} {'world':<6} {'C 1 core':>9} {'CasADi 1':>9} {'C/CasADi':>9} "
             f"{'Dask all':>9} {'per core':>9} {'overhead':>9}   target {TARGET:g} runs/s per core (C)"]
    for r in rows:
        verdict = "met" if r.c_runs_per_s >= TARGET else f"missed by {100 * (1 - r.c_runs_per_s / TARGET):.0f}%"
        lines.append(f"  {r.design:<17} {r.world:<6} {r.c_runs_per_s:9.1f} {r.casadi_runs_per_s:9.1f} "
                     f"{r.c_runs_per_s / r.casadi_runs_per_s:8.1f}x {r.dask_runs_per_s:9.1f} {r.dask_per_core:9.1f} "
                     f"{100 * r.dask_overhead:8.1f}%   {verdict}")
    lines.append(f"  (runs/s; Dask: a LocalCluster of {r0.dask_workers} workers, its overhead the share of the "
                 "workers' time spent neither running nor building)")
    return "\n".join(lines)


def as_json(rows: list[CampaignBenchRow]) -> list[dict]:
    return [{**asdict(r), "dask_per_core": r.dask_per_core} for r in rows]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--design", action="append", default=[])
    args = ap.parse_args(argv)
    print(format_rows(bench_campaigns(args.design or DESIGNS, args.samples, args.repeats, args.workers)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

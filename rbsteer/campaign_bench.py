"""Campaign throughput: compiled runs (harness.compiled) beside the CasADi reference, same runs.

    python -m rbsteer.campaign_bench [--samples N] [--threads T] [--design NAME ...]

Runs of 20 s at 1 ms, under the issue's world (body spread 0.1, noise 1e-3, tau_max
50 N m, delay 1) and without it; prints runs per second in all and per thread, for
each backend. A benchmark, not a test: no timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import os

from design.library import builtin

from .campaign import run_campaign

__all__ = ["bench", "main", "WORLD"]

WORLD = dict(body_spread=0.1, noise=1e-3, tau_max=50.0, delay=1)


def bench(name: str, samples: int, threads: int, world: bool) -> dict:
    """{backend: runs per second} for ``samples`` runs of 20 s at 1 ms on ``threads`` threads."""
    d = builtin(name)
    kw = dict(samples=samples, t_final=20.0, dt=1e-3, threads=threads, **(WORLD if world else {}))
    return {b: run_campaign(d, backend=b, **kw).runs_per_second for b in ("c", "casadi")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--design", action="append", default=[])
    args = ap.parse_args(argv)
    print(f"{'design':<17} {'world':<9} {'C runs/s':>9} {'per core':>9} {'CasADi':>9} {'per core':>9} {'ratio':>6}"
          f"   ({args.samples} runs of 20 s at 1 ms, {args.threads} threads)")
    for name in args.design or ["smooth-steering", "paper-adaptive"]:
        for world in (False, True):
            r = bench(name, args.samples, args.threads, world)
            c, ref = r["c"], r["casadi"]
            print(f"{name:<17} {'issue' if world else 'ideal':<9} {c:9.1f} {c / args.threads:9.1f} {ref:9.1f} "
                  f"{ref / args.threads:9.1f} {c / ref:5.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

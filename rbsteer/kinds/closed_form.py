"""The commands' part of a closed-form law: rbsteer.simulate, rbsteer.robustness, the campaign, harness.bench."""

from __future__ import annotations

from design.spec import Design

from .registry import RUNS

__all__ = ["ClosedFormRuns"]


@RUNS.register(Design)
class ClosedFormRuns:
    bench_key, bench_empty = "results", []

    def simulate(self, design, **options):
        from ..simulate import run_closed_form

        return run_closed_form(design, **options)

    def summary(self, design, result):
        from ..simulate import summary

        return summary(result, design.plant)

    def plot(self, design, result, path):
        from ..plots import plot_trajectory

        plot_trajectory(result, path)

    def write_csv(self, design, result, path):
        from ..simulate import write_csv

        write_csv(result, path)

    def robustness(self, design, tau_max, t_final, dt, tol):
        from ..robustness import robustness

        return robustness(design, tau_max, t_final=t_final, dt=dt, tol=tol)

    def campaign_refusal(self, design):
        return None

    def reference(self, design):
        from harness.kinds import part

        return part(design).reference(design)  # the harness's: the C's operations through CasADi

    def campaign(self, design, **options):
        from ..campaign import run_campaign

        return run_campaign(design, **options)

    def bench(self, designs, options):
        import tempfile
        from pathlib import Path

        from design.parallel import ordered_map
        from harness.bench import as_json, build_bench, format_report, time_bench

        from .. import progress

        todo = [(d, method) for d in designs for method in ("rk4", "euler")]
        with tempfile.TemporaryDirectory() as tmp, progress.steps(2 * len(todo), "step"):
            # built, checked and counted on every core; timed one after another, alone
            progress.step(f"building, checking and counting {len(todo)} programs", weight=len(todo))
            built = ordered_map([lambda d=d, m=m: build_bench(d, m, Path(tmp) / f"{d.name}-{m}",
                                                              callgrind=options["callgrind"]) for d, m in todo])
            results = []
            for (d, method), b in zip(todo, built):
                progress.step(f"timing {d.name}, {method}")
                results.append(time_bench(b, calls=options["calls"], runs=options["runs"]))
        return as_json(results, None)["results"], format_report(results, None)

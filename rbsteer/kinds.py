"""The command line's part of each controller kind: how simulate, robustness, sweep and bench run it.

`part(design)` finds the part registered for the design's kind (`design.kind.KindRegistry`);
the commands (`rbsteer.commands`) call only what `KindRuns` lists.
"""

from __future__ import annotations

from typing import Protocol

from design.errors import RbsteerError
from design.kind import KindRegistry
from design.nmpc import Nmpc
from design.spec import Design

__all__ = ["KindRuns", "RUNS", "part", "find"]


class KindRuns(Protocol):
    """What the commands ask of a kind."""

    #: the key of its section in ``rbsteer bench --json``, and that section's value when no design ran
    bench_key: str
    bench_empty: object

    def simulate(self, design, **options):
        """One closed-loop run with the options of `rbsteer.commands.simulate.run`, parsed."""

    def summary(self, design, result) -> list:
        """`rbsteer simulate`'s lines for ``result``."""

    def outputs_refusal(self, design) -> str | None:
        """None when ``--plot`` and ``--csv`` serve it, else why not."""

    def plot(self, result, path) -> None: ...

    def write_csv(self, result, path) -> None: ...

    def robustness(self, design, tau_max: float, t_final: float, dt: float, tol: float) -> list:
        """`rbsteer.robustness.Row` per case at the bound ``tau_max``."""

    def campaign_refusal(self, design) -> str | None:
        """None when `rbsteer sweep` can run it, else why not."""

    def bench(self, designs, options) -> tuple:
        """(its ``--json`` section's value, its text) for ``designs`` of this kind."""


RUNS = KindRegistry("simulation")


def part(design) -> KindRuns:
    return RUNS.part(design)


def find(design) -> KindRuns | None:
    return RUNS.find(design)


@RUNS.register(Design)
class ClosedFormRuns:
    bench_key, bench_empty = "results", []

    def simulate(self, design, **options):
        from .simulate import run_closed_form

        return run_closed_form(design, **options)

    def summary(self, design, result):
        from .simulate import summary

        return summary(result, design.plant)

    def outputs_refusal(self, design):
        return None

    def plot(self, result, path):
        from .plots import plot_trajectory

        plot_trajectory(result, path)

    def write_csv(self, result, path):
        from .simulate import write_csv

        write_csv(result, path)

    def robustness(self, design, tau_max, t_final, dt, tol):
        from .robustness import robustness

        return robustness(design, tau_max, t_final=t_final, dt=dt, tol=tol)

    def campaign_refusal(self, design):
        return None

    def bench(self, designs, options):
        import tempfile
        from pathlib import Path

        from harness.bench import as_json, bench_design, format_report

        with tempfile.TemporaryDirectory() as tmp:
            results = [bench_design(d, method, Path(tmp) / f"{d.name}-{method}", calls=options["calls"],
                                    runs=options["runs"], callgrind=options["callgrind"])
                       for d in designs for method in ("rk4", "euler")]
        return as_json(results, None)["results"], format_report(results, None)


@RUNS.register(Nmpc)
class NmpcRuns:
    bench_key, bench_empty = "nmpc", None

    def simulate(self, design, **options):
        from .nmpc_sim import run_nmpc

        return run_nmpc(design, **options)

    def summary(self, design, result):
        from .nmpc_sim import summary_nmpc

        return summary_nmpc(result, design)

    def outputs_refusal(self, design):
        return f"design {design.name} is an NMPC controller: {_NO_OUTPUTS}"

    def plot(self, result, path):
        raise RbsteerError(_NO_OUTPUTS)

    def write_csv(self, result, path):
        raise RbsteerError(_NO_OUTPUTS)


    def robustness(self, design, tau_max, t_final, dt, tol):
        from .nmpc_sim import robustness_nmpc

        return robustness_nmpc(design, tau_max, t_final=t_final, tol=tol)  # at its own sample period

    def campaign_refusal(self, design):
        return ("an NMPC controller, not a Design: a campaign runs a closed-form law's generated step and its V "
                "(rbsteer simulate and rbsteer robustness run an NMPC design)")

    def bench(self, designs, options):
        from .nmpc_bench import format_nmpc, nmpc_bench

        rep = nmpc_bench(designs, runs=options["runs"])
        return rep, format_nmpc(rep)


#: Why an NMPC run has no --plot or --csv (yet).
_NO_OUTPUTS = "--plot and --csv draw a closed-form law's error variables and its V, which an NMPC design has not"

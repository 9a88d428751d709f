"""The commands' part of an NMPC design: rbsteer.nmpc_sim (simulate, robustness), rbsteer.nmpc_campaign
(sweep) and rbsteer.nmpc_bench."""

from __future__ import annotations

from design.errors import RbsteerError
from design.nmpc import Nmpc

from .registry import RUNS

__all__ = ["NmpcRuns"]


@RUNS.register(Nmpc)
class NmpcRuns:
    bench_key, bench_empty = "nmpc", None

    def simulate(self, design, **options):
        from ..nmpc_sim import run_nmpc

        return run_nmpc(design, **options)

    def summary(self, design, result):
        from ..nmpc_sim import summary_nmpc

        return summary_nmpc(result, design)

    def plot(self, design, result, path):
        from ..nmpc_sim import trajectory_nmpc
        from ..plots import plot_trajectory

        plot_trajectory(trajectory_nmpc(result, design), path)

    def write_csv(self, design, result, path):
        from ..nmpc_sim import trajectory_nmpc
        from ..simulate import write_csv

        write_csv(trajectory_nmpc(result, design), path)

    def robustness(self, design, tau_max, t_final, dt, tol):
        from ..nmpc_sim import robustness_nmpc

        if design.setpoint is not None:
            raise RbsteerError(f"design {design.name} steers to the set point {design.setpoint}; robustness measures "
                               "|x| from rest, so it serves designs that steer to rest only")

        return robustness_nmpc(design, tau_max, t_final=t_final, tol=tol)  # at its own sample period

    def campaign_refusal(self, design):
        if design.setpoint is not None:  # a campaign's starts, settling and |x(T)| are measured from rest
            return (f"design {design.name} steers to the set point {design.setpoint}; a campaign draws its starts "
                    "around rest and measures |x| from it, so it sweeps designs that steer to rest only")
        return None

    def reference(self, design):
        from harness.kinds import part

        return part(design).reference(design)  # the harness's: the C's operations through CasADi

    def campaign(self, design, **options):
        from ..nmpc_campaign import run_nmpc_campaign

        return run_nmpc_campaign(design, **options)

    def bench(self, designs, options):
        from ..nmpc_bench import format_nmpc, nmpc_bench

        rep = nmpc_bench(designs, runs=options["runs"], soak_episodes=options.get("soak_episodes", 1000),
                         replay_starts=4 if options.get("quick") else 40,
                         solver_starts=2 if options.get("quick") else 20,
                         projection_runs=10 if options.get("quick") else 1000)
        return rep, format_nmpc(rep)

"""The commands' part of a composition (an estimator feeding a controller): rbsteer.composed_sim (simulate) and
harness.composed_runs (sweep, in C)."""

from __future__ import annotations

from design.composition import Composition
from design.errors import RbsteerError

from .registry import RUNS

__all__ = ["CompositionRuns"]


@RUNS.register(Composition)
class CompositionRuns:
    bench_key, bench_empty = "compositions", None

    def simulate(self, design, x0=None, xi0=None, plant_params=None, gains=None, t_final=None, mode=None, dt=None,
                 body=None, tau_max=None, noise=0.0, seed=0, tol=1e-3, delay=0, gyro_dt=None):
        from ..composed_sim import simulate_composed

        refused = [name for name, v in (("--xi0", xi0), ("--inertia", plant_params), ("--gains", gains)) if v]
        if refused or mode == "continuous":
            raise RbsteerError(f"{design.name} is a composition: its parts run at their own rates with their own "
                               f"gains and the model's parameters (no {', '.join(refused) or '--mode continuous'})")
        for name, v in (("--dt", dt), ("the world's gyro sample", gyro_dt)):
            if v is not None and abs(v - design.gyro_dt) > 1e-15:
                raise RbsteerError(f"{design.name}'s estimator runs every {design.gyro_dt:g} s: {name} {v:g} s is "
                                   "not its own")
        return simulate_composed(design, self._controller(design), x0=x0, t_final=t_final, body=body,
                                 tau_max=tau_max, noise=noise, seed=seed, tol=tol, delay=delay)

    @staticmethod
    def _controller(design):
        from .registry import part

        return part(design.controller).reference(design.controller)

    def summary(self, design, result):
        from ..composed_sim import summary_composed

        return summary_composed(result, design)

    def plot(self, design, result, path):
        from ..composed_sim import trajectory_composed
        from ..plots import plot_trajectory

        plot_trajectory(trajectory_composed(result, design), path)

    def write_csv(self, design, result, path):
        from ..composed_sim import trajectory_composed
        from ..simulate import write_csv

        write_csv(trajectory_composed(result, design), path)

    def robustness(self, design, tau_max, t_final, dt, tol):
        raise RbsteerError(f"{design.name}: rbsteer robustness compares single controllers; fly a composition "
                           "with rbsteer simulate or sweep --world flight")

    def campaign_refusal(self, design):
        return None

    def reference(self, design):
        raise RbsteerError(f"{design.name} is a composition, not a part of one")

    def campaign(self, design, **options):
        from ..composed_campaign import run_composed_campaign

        return run_composed_campaign(design, self._controller(design) if options.get("backend") == "casadi" else None,
                                     **options)

    def bench(self, designs, options):
        why = "a composition's figures are rbsteer sweep --world flight's (docs/performance.md#the-flight-world)"
        return {"skipped": {d.name: why for d in designs}}, "\n".join(f"{d.name}: skipped: {why}" for d in designs)

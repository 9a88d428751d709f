"""The commands' part of an estimator: verify, generate and harness serve it; the closed-loop commands refuse it.

An estimator steers nothing: it runs in closed loop only composed with a controller (issue 18 §3), so
``simulate``, ``robustness`` and ``sweep`` refuse it in one line, and ``bench`` skips it, naming why.
"""

from __future__ import annotations

from design.errors import RbsteerError
from design.estimator import Ekf

from .registry import RUNS

__all__ = ["EstimatorRuns", "WHY"]

#: The one line of every command that runs a closed loop.
WHY = ("an estimator steers nothing: it runs in closed loop composed with a controller (ekf-nmpc-detumble, "
       "ekf-fast-steering; rbsteer verify, generate and harness serve it alone)")


@RUNS.register(Ekf)
class EstimatorRuns:
    bench_key, bench_empty = "estimator", None

    def simulate(self, design, **options):
        raise RbsteerError(f"{design.name}: {WHY}")

    def summary(self, design, result):
        raise RbsteerError(f"{design.name}: {WHY}")

    def plot(self, design, result, path):
        raise RbsteerError(f"{design.name}: {WHY}")

    def write_csv(self, design, result, path):
        raise RbsteerError(f"{design.name}: {WHY}")

    def robustness(self, design, tau_max, t_final, dt, tol):
        raise RbsteerError(f"{design.name}: {WHY}")

    def campaign_refusal(self, design):
        return WHY

    def campaign(self, design, **options):
        raise RbsteerError(f"{design.name}: {WHY}")

    def reference(self, design):
        raise RbsteerError(f"{design.name} estimates; a composition's controller steers (design.composition)")

    def bench(self, designs, options):
        return {"skipped": {d.name: WHY for d in designs}}, "\n".join(f"{d.name}: skipped: {WHY}" for d in designs)

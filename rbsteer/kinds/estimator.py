"""The commands' part of an estimator: verify, generate and harness serve it; the closed-loop commands refuse it.

An estimator steers nothing: it runs in closed loop only composed with a controller (issue 18 §3), so
``simulate``, ``robustness`` and ``sweep`` refuse it in one line. ``bench`` runs its float build against its
double build over ``--drift-steps`` noisy samples (`harness.estimator_drift`), or skips it, naming why.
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
        steps = int(options.get("drift_steps", 0))
        if not steps:
            why = "the float-against-double drift is skipped (--drift-steps 0)"
            return {"skipped": {d.name: why for d in designs}}, "\n".join(f"{d.name}: {why}" for d in designs)
        from harness.estimator_drift import estimator_drift, format_estimator_drift

        rows = {d.name: estimator_drift(d, steps) for d in designs if "float" in d.precisions}
        values = {"drift": {n: {"steps": r.steps, "sigma": r.sigma, "worst": r.worst, "holds": r.holds,
                                "double": dict(zip(r.names, map(float, r.double))),
                                "float": dict(zip(r.names, map(float, r.float))),
                                "positive_definite": {k: r.positive_definite(k) for k in r.covariance}}
                            for n, r in rows.items()}}
        return values, "\n".join(format_estimator_drift(r) for r in rows.values())

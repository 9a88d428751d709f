"""The rbsteer layer's registry of kinds and what it asks of one (re-exported by rbsteer.kinds)."""

from __future__ import annotations

from typing import Protocol

from design.kind import KindRegistry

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

    def plot(self, design, result, path) -> None: ...

    def write_csv(self, design, result, path) -> None: ...

    def robustness(self, design, tau_max: float, t_final: float, dt: float, tol: float) -> list:
        """`rbsteer.robustness.Row` per case at the bound ``tau_max``."""

    def campaign_refusal(self, design) -> str | None:
        """None when `rbsteer sweep` can run it, else why not."""

    def reference(self, design):
        """Its sample in Python, for a composition to call: an object with ``init() -> state`` and
        ``step(state, x, p, dt) -> (tau, state)`` (the C's operations, through CasADi)."""

    def campaign(self, design, **options):
        """Its campaign (`rbsteer.campaign.CampaignReport`) with the options of `rbsteer.campaign.run_campaign`."""

    def bench(self, designs, options) -> tuple:
        """(its ``--json`` section's value, its text) for ``designs`` of this kind."""


RUNS = KindRegistry("simulation")


def part(design) -> KindRuns:
    return RUNS.part(design)


def find(design) -> KindRuns | None:
    return RUNS.find(design)

"""`rbsteer sweep`'s campaigns of several designs: each by its kind, on one Dask cluster for them all.

A law's campaign is `rbsteer.campaign.run_campaign`, an NMPC design's `rbsteer.nmpc_campaign`, a
composition's `rbsteer.composed_campaign`: each kind's part (`rbsteer.kinds`) says which, and why
a kind has none (the estimator alone steers nothing).
"""

from __future__ import annotations

import contextlib

from design.errors import RbsteerError

from . import progress
from .campaign import CampaignReport, _check_scheduler
from .kinds import find, part

__all__ = ["supports", "run_campaigns"]


def supports(design) -> str | None:
    """None when a campaign can run ``design``, else why not: its kind's reason (`rbsteer.kinds`)."""
    found = find(design)
    if found is not None:
        return found.campaign_refusal(design)
    return f"not a Design (a {type(design).__name__}): a campaign runs a Design's generated step and its V"


def run_campaigns(designs, names, bodies=None, scheduler: str = "threads", workers: int | None = None,
                  on_report=None, fixed_start: bool = False, reference: int = 0, **kw):
    """Each design's campaign, by its kind (`rbsteer.kinds`: `run_campaign` for a law), on each design it
    `supports` (``names``: how the user named them, for the worst runs' commands; ``bodies``: each one's true
    plant, or None), on one Dask cluster for them all; ``on_report(report)`` as each is done.
    ``fixed_start``: also the same runs from the design's own x(0), in the report's ``fixed_start``;
    ``reference``: the first that many runs' settle times against their own minimum times (`rbsteer.references`,
    solved once for every design that flies the same runs). Returns (reports, {name: why it was skipped})."""
    bodies = bodies or [None] * len(designs)
    todo = [(d, n, b) for d, n, b in zip(designs, names, bodies) if supports(d) is None]
    skipped = {n: supports(d) for d, n in zip(designs, names) if supports(d) is not None}
    if not todo:
        raise RbsteerError("no design a campaign can run: " + "; ".join(f"{n}: {w}" for n, w in skipped.items()))
    dask = _check_scheduler(scheduler, kw.get("backend", "c"))
    with contextlib.ExitStack() as stack:
        client = None
        if dask:
            from .campaign_dask import connect

            client = stack.enter_context(connect(None if scheduler == "local" else scheduler, workers))
        reports, solved = [], {}
        # a design's share of the line: its runs' simulated time (a 200 s campaign takes ten of a 20 s one)
        weights = [(kw.get("t_final") or d.t_final) * kw.get("samples", 100) for d, _, _ in todo]
        with progress.steps(sum(weights), "sweep"):
            for i, ((d, n, b), w) in enumerate(zip(todo, weights)):
                progress.step(f"{n} ({i + 1} of {len(todo)})", weight=w)
                rep = part(d).campaign(d, design_arg=n, body=b, scheduler=scheduler, client=client,
                                       **dict(kw, keep_outcomes=kw.get("keep_outcomes") or reference > 0))
                if reference > 0:
                    rep.reference = _reference(d, rep, reference, client, solved)
                if fixed_start:
                    rep.fixed_start = _fixed_start(
                        part(d).campaign(d, design_arg=n, body=b, scheduler=scheduler, client=client,
                                         **dict(kw, x0=tuple(d.x0), out=None)))
                reports.append(rep)
                if on_report is not None:
                    on_report(reports[-1])
    return reports, skipped


def _reference(d, rep: CampaignReport, n: int, client, solved: dict) -> dict:
    """`rbsteer.references.summary` of the first ``n`` runs of ``rep``; minimum times cached in ``solved`` by run."""
    from .references import reference_times, summary

    runs, outcomes = rep.extra["runs"][:n], rep.extra["outcomes"][:n]
    key = lambda r: (d.plant.name, r.x0, r.body, rep.tau_max, rep.tol)  # noqa: E731
    todo = [r for r in runs if key(r) not in solved]
    for r, t in zip(todo, reference_times(d.plant, todo, rep.tau_max, rep.tol, client)):
        solved[key(r)] = t
    return summary([o.settle_time for o in outcomes], [solved[key(r)] for r in runs], rep.t_final)


def _fixed_start(rep: CampaignReport) -> dict:
    """The figures of a campaign whose runs all start at one x(0) (the worst run's command included)."""
    return {"x0": rep.worst["x0"], "fraction_settled": rep.fraction_settled, "settle_time": rep.settle_time,
            "final_norm": rep.final_norm, "bad_rc": rep.bad_rc, "worst": rep.worst}

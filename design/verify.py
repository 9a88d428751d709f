"""`rbsteer verify`'s core: every claim of the selected designs, the paper's and their own."""

from __future__ import annotations

from functools import partial

from .cache import cached_all
from .claim import Claim
from .ledger import design_claims
from .paper.claims import paper_claims, plant_claims
from .parallel import ordered_map

__all__ = ["verify"]


def verify(designs, use_cache: bool = True, jobs: int | None = None, counts: dict | None = None) -> list[Claim]:
    """Every claim of ``designs``: the paper's (once, if a paper design is among them) and each design's own,
    from the verdict cache where nothing they depend on changed (`design.cache`; ``use_cache=False``
    decides every one afresh). The rest are decided on up to ``jobs`` cores (`design.parallel`; default one
    a core, ``RBSTEER_JOBS`` caps it); the claims come in the same order either way. ``counts``, if given,
    gets how many sets of claims were ``cached`` and ``decided``."""
    tasks = [(None, "plant-claims", plant_claims)] if any(d.paper for d in designs) else []
    costs = [0.1] * len(tasks)
    for d in designs:
        if d.paper:
            tasks.append((d, "paper-claims", lambda d=d: paper_claims(d)))
            costs.append(1.0)
        tasks.append((d, "claims", lambda d=d: design_claims(d)))
        costs.append(float(getattr(d, "decide_cost", 1.0)))
    run = partial(ordered_map, jobs=jobs, costs=costs)
    return [c for claims in cached_all(tasks, use_cache, run, counts) for c in claims]


def explanations() -> dict:
    """Plain-words explanation of every claim id: the paper's notes and the registry's entries."""
    from .estimator_claims import ESTIMATOR_REGISTRY
    from .ledger import CLAIMS
    from .nmpc_claims import NMPC_REGISTRY
    from .paper.notes import EXPLANATIONS

    registries = {**CLAIMS, **NMPC_REGISTRY, **ESTIMATOR_REGISTRY}
    return {**EXPLANATIONS, **{cid: c.explanation for cid, c in registries.items()}}

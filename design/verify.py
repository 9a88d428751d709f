"""`rbsteer verify`'s core: every claim of the selected designs, the paper's and their own."""

from __future__ import annotations

from .cache import cached
from .claim import Claim
from .ledger import design_claims
from .paper.claims import paper_claims, plant_claims

__all__ = ["verify"]


def verify(designs, use_cache: bool = True) -> list[Claim]:
    """Every claim of ``designs``: the paper's (once, if a paper design is among them) and each design's own,
    from the verdict cache where nothing they depend on changed (`design.cache`; ``use_cache=False``
    decides every one afresh)."""
    out = []
    if any(d.paper for d in designs):
        out += cached(None, "plant-claims", plant_claims, use_cache)
    for d in designs:
        if d.paper:
            out += cached(d, "paper-claims", lambda d=d: paper_claims(d), use_cache)
        out += cached(d, "claims", lambda d=d: design_claims(d), use_cache)
    return out


def explanations() -> dict:
    """Plain-words explanation of every claim id: the paper's notes and the registry's entries."""
    from .estimator_claims import ESTIMATOR_REGISTRY
    from .ledger import CLAIMS
    from .nmpc_claims import NMPC_REGISTRY
    from .paper.notes import EXPLANATIONS

    registries = {**CLAIMS, **NMPC_REGISTRY, **ESTIMATOR_REGISTRY}
    return {**EXPLANATIONS, **{cid: c.explanation for cid, c in registries.items()}}

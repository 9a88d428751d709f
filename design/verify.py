"""`rbsteer verify`'s core: every claim of the selected designs, the paper's and their own."""

from __future__ import annotations

from .claim import Claim
from .ledger import design_claims
from .paper.claims import paper_claims, plant_claims

__all__ = ["verify"]


def verify(designs) -> list[Claim]:
    """Every claim of ``designs``: the paper's (once, if a paper design is among them) and each design's own."""
    out = []
    if any(d.paper for d in designs):
        out += plant_claims()
    for d in designs:
        if d.paper:
            out += paper_claims(d)
        out += design_claims(d)
    return out


def explanations() -> dict:
    """Plain-words explanation of every claim id: the paper's notes and the registry's entries."""
    from .ledger import CLAIMS
    from .nmpc_claims import NMPC_REGISTRY
    from .paper.notes import EXPLANATIONS

    return {**EXPLANATIONS, **{cid: c.explanation for cid, c in {**CLAIMS, **NMPC_REGISTRY}.items()}}

"""A ledger entry: one checked claim, its verdict, and the evidence that decided it."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["FAILS", "HOLDS", "HOLDS_IF", "UNDECIDED", "VERDICTS", "Claim"]

HOLDS, FAILS, HOLDS_IF, UNDECIDED = "holds", "fails", "holds-if", "undecided"
VERDICTS = (HOLDS, FAILS, HOLDS_IF, UNDECIDED)


@dataclass
class Claim:
    """One checked claim.

    ``verdict`` is computed by a check, never written by hand; ``condition`` is
    the parameter condition of a ``holds-if``; ``evidence`` is plain text (the
    computed expression, residual or counterexample); ``math`` holds the same
    evidence as (label, SymPy expression) pairs, typeset in Markdown reports.
    ``requirement`` marks the claims whose failure fails ``rbsteer verify``.
    """

    design: str
    id: str
    equation: str
    statement: str
    verdict: str
    condition: str = ""
    evidence: str = ""
    math: list = field(default_factory=list)
    requirement: bool = False

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"unknown verdict {self.verdict!r}")

    def as_dict(self) -> dict:
        """The public JSON record (fields: design, id, equation, statement, verdict, condition, evidence)."""
        return {k: getattr(self, k) for k in ("design", "id", "equation", "statement", "verdict",
                                               "condition", "evidence")}

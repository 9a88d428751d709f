"""A ledger entry: one checked claim, its verdict, and the evidence that decided it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

__all__ = ["CERTIFIED", "EXACT", "FAILS", "HOLDS", "HOLDS_IF", "KINDS", "NUMERICAL", "UNDECIDED", "VERDICTS", "Claim",
           "decided", "reason"]

HOLDS, FAILS, HOLDS_IF, UNDECIDED = "holds", "fails", "holds-if", "undecided"
VERDICTS = (HOLDS, FAILS, HOLDS_IF, UNDECIDED)
#: What a verdict rests on: exact algebra; a bound with a proof (interval arithmetic); numerical evidence.
EXACT, CERTIFIED, NUMERICAL = "exact", "certified", "numerical"
KINDS = (EXACT, CERTIFIED, NUMERICAL)


@dataclass
class Claim:
    """One checked claim.

    ``verdict`` is computed by a check, never written by hand; ``condition`` is
    the parameter condition of a ``holds-if``; ``evidence`` is plain text (the
    computed expression, residual or counterexample); ``math`` holds the same
    evidence as (label, SymPy expression) pairs, typeset in Markdown reports.
    ``requirement`` marks the claims whose failure fails ``rbsteer verify``. ``kind``
    says what the verdict rests on: ``exact`` (SymPy algebra), ``certified`` (a
    bound with a proof, e.g. interval arithmetic) or ``numerical`` (sampled or
    simulated evidence, with the grid and tolerance in the evidence). ``figure``
    is the claim's measured quantity in a few words (``c* = 0.012``), shown in
    the generated header.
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
    kind: str = EXACT
    figure: str = ""

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"unknown verdict {self.verdict!r}")
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r}")

    def as_dict(self) -> dict:
        """The public JSON record (design, id, equation, statement, verdict, kind, condition, evidence, figure)."""
        return {k: getattr(self, k) for k in ("design", "id", "equation", "statement", "verdict", "kind",
                                               "condition", "evidence", "figure")}


#: A SymPy Dummy as its message prints it (``_x1``): the checks' error coordinates, named by the design.
_DUMMY = re.compile(r"(?<![\w.])_([A-Za-z]\w*)")
#: SymPy messages a reader cannot act on, as reasons: exception name -> (message pattern, reason).
_SYMPY_REASONS = {
    "PolynomialError": (re.compile(r"^(.+?) contains an element of the set of generators"),
                        "{0} is not a polynomial, and this check handles polynomials only"),
}


def reason(exc) -> str:
    """An exception as one line of text, even when its message spans lines or fails to print.

    Symbols are given by the design's names (``x1``, not SymPy's ``_x1``), and the SymPy
    messages of `_SYMPY_REASONS` as the reason in words.
    """
    try:
        text = str(exc)
    except Exception:
        text = ""
    first = _DUMMY.sub(r"\1", text.strip().splitlines()[0]) if text.strip() else ""
    rule = _SYMPY_REASONS.get(type(exc).__name__)
    match = rule[0].match(first) if rule else None
    if match:
        return rule[1].format(*match.groups())
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


def decided(check, design: str, cid: str, equation: str, statement: str) -> Claim:
    """``check()``, the claim it decides; ``undecided`` with the reason if the check raises.

    Every claim goes through here (`design.ledger.decide`, `design.paper.claims`): any
    check on any design gives a verdict, never a traceback.
    """
    try:
        return check()
    except Exception as exc:
        return Claim(design, cid, equation, statement, UNDECIDED, "",
                     f"the check could not decide this design: {reason(exc)}")

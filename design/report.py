"""The ledger as a readable table, as JSON, and as a Markdown report with typeset expressions."""

from __future__ import annotations

import json
import textwrap

import sympy as sp

from .claim import Claim
from .text import plain

__all__ = ["markdown", "summary", "table", "to_json", "verdict_line"]


def table(claims: list[Claim], width: int = 100) -> str:
    """A plain-text table: design, id, verdict, condition, then the wrapped evidence."""
    lines = []
    current = None
    for c in claims:
        if c.design != current:
            current = c.design
            lines += ["", f"== {current} ==", f"{'id':<24} {'eq.':<10} {'verdict':<10} condition"]
        lines.append(f"{c.id:<24} {c.equation:<10} {c.verdict:<10} {c.condition}")
        lines += textwrap.wrap(c.evidence, width, initial_indent="    ", subsequent_indent="    ")
    lines.append("")
    lines.append(summary(claims))
    return "\n".join(lines).lstrip("\n")


def summary(claims: list[Claim]) -> str:
    """One line: counts of each verdict, and the requirements that fail."""
    counts = {}
    for c in claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    failed = [f"{c.design}:{c.id}" for c in claims if c.requirement and c.verdict == "fails"]
    req = (f"requirements failing: {', '.join(failed)}" if failed else
           f"requirements held: {sum(c.requirement for c in claims)}")
    return f"{len(claims)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + f"; {req}"


def verdict_line(design: str, claims: list[Claim]) -> str:
    """One line: each claim's verdict (the header of the generated C lists them in full), and the
    claims the checks did not decide."""
    parts = [f"{c.id} {c.verdict}" + (f" ({c.condition})" if c.condition else "") for c in claims]
    open_ = [c.id for c in claims if c.verdict == "undecided"]
    tail = f"; not decided: {', '.join(open_)}" if open_ else "; every claim decided"
    return f"{design}: " + ", ".join(parts) + tail


def to_json(claims: list[Claim]) -> str:
    return json.dumps([c.as_dict() for c in claims], indent=2)


def _latex(expr) -> str:
    if isinstance(expr, sp.MatrixBase):
        expr = expr.applyfunc(plain)
    else:
        expr = plain(expr)
    return sp.latex(expr)


def markdown(claims: list[Claim], explanations: dict | None = None) -> str:
    """A Markdown report: one section per design, each claim with its evidence typeset."""
    out = ["# rbsteer verification report", "", summary(claims), ""]
    current = None
    for c in claims:
        if c.design != current:
            current = c.design
            out += [f"## {current}", ""]
        cond = f" if {c.condition}" if c.condition else ""
        out += [f"### `{c.id}` — **{c.verdict}**{cond}", "",
                f"*Equation {c.equation}.* {c.statement}" if c.equation else c.statement, "",
                c.evidence, ""]
        for label, expr in c.math:
            out += [f"$$ {label} = {_latex(expr)} $$", ""]
        if explanations and c.id in explanations:
            out += [f"> {explanations[c.id]}", ""]
    return "\n".join(out)

"""`rbsteer verify`: decide every claim of the designs; exit 1 if a design's requirement fails."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run"]


def run(design=(), json=False, report=None, no_cache=False, load_timeout=None, on_stuck=None, emit=say) -> Report:
    from design.report import markdown, table, to_json
    from design.verify import explanations, verify

    claims = verify(load(design, load_timeout, on_stuck), use_cache=not no_cache)
    if report:
        from codegen.atomic import write_text

        write_text(report, markdown(claims, explanations()))
    emit(to_json(claims) if json else table(claims))
    return Report(1 if any(c.requirement and c.verdict == "fails" for c in claims) else 0, {"claims": claims})

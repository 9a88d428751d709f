"""`rbsteer verify`: decide every claim of the designs; exit 1 if a design's requirement fails."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run"]


def run(design=(), json=False, report=None, no_cache=False, load_timeout=None, on_stuck=None, emit=say) -> Report:
    from rbsteer import outputs

    # built-in designs only: their whole output, kept by a key of rbsteer's source (rbsteer.outputs)
    k = None if report or no_cache else outputs.key("verify", list(design), json)
    kept = outputs.recall(k) if k else None
    if kept is not None:
        emit(kept[0])
        return Report(kept[1], {"claims": None, "kept": True})

    from design.library import ALL
    from design.report import markdown, table, to_json
    from design.verify import explanations, verify

    claims = verify(load(design, load_timeout, on_stuck), use_cache=not no_cache)
    if report:
        from codegen.atomic import write_text

        write_text(report, markdown(claims, explanations()))
    text = to_json(claims) if json else table(claims)
    code = 1 if any(c.requirement and c.verdict == "fails" for c in claims) else 0
    if k and all(n in ALL for n in design):
        outputs.keep(k, text, code)
    emit(text)
    return Report(code, {"claims": claims})

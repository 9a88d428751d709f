"""`rbsteer figures`: redraw the figures of docs/figures/."""

from __future__ import annotations

from . import Report, say

__all__ = ["run"]


def run(out="docs/figures", emit=say) -> Report:
    from rbsteer.figures import write_figures

    paths = list(write_figures(out))
    for path in paths:
        emit(f"wrote {path}")
    return Report(0, {"paths": paths})

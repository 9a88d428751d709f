"""`rbsteer build`: the main job (verify, generate, compile, harness) for every built-in design."""

from __future__ import annotations

from . import Report, say

__all__ = ["run"]


def run(out="generated_c", method="rk4", real=None, emit=say) -> Report:
    from rbsteer.pipeline import build

    return Report(build(out, method, real or ("double",), emit=emit))

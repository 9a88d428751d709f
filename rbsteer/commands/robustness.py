"""`rbsteer robustness`: the time to settle at the torque limit with a wrong body and noise, per design and bound."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run", "DEFAULT_BOUNDS"]

#: The torque bounds [N m] when none is given.
DEFAULT_BOUNDS = (50.0, 500.0)


def run(design=(), tau_max=None, t_final=100.0, dt=1e-3, tol=1e-3, json=False, load_timeout=None, on_stuck=None,
        emit=say) -> Report:
    import json as _json
    from dataclasses import asdict

    from design.library import ROBUSTNESS_DEFAULT
    from rbsteer import kinds
    from rbsteer.robustness import format_table

    rows = []
    for d in load(design or ROBUSTNESS_DEFAULT, load_timeout, on_stuck):
        for bound in tau_max or DEFAULT_BOUNDS:
            rows += kinds.part(d).robustness(d, bound, t_final, dt, tol)
    emit(_json.dumps([asdict(r) for r in rows], indent=2) if json else format_table(rows, t_final))
    return Report(0, {"rows": rows})

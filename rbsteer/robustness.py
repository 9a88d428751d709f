"""How robust a law is at the torque limit: the time to settle with a bounded actuator, a wrong body, noise.

Every case is one sampled closed loop (`rbsteer.simulate`, the controller through
the `step` Function exported to C) from the design's x0, with the torque clipped
per axis, and reports the time from which |x| stays below ``tol`` to the end of
the run, or the final |x| where it never does. The cases: the exact body; the true
body 10% heavier on every axis; each of the eight per-axis +-10% errors (the
worst of them reported, and which); Gaussian measurement noise. The controller
always keeps the nominal body.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .simulate import make_setup, simulate, with_true_plant

__all__ = ["Case", "Row", "CASES", "robustness", "format_table"]


@dataclass(frozen=True)
class Case:
    name: str
    scale: tuple | None = None  # the true body = nominal x scale, per parameter
    noise: float = 0.0


def _per_axis(n: int) -> tuple:
    return tuple(Case("per-axis " + "".join("+" if s > 0 else "-" for s in signs),
                      tuple(1 + 0.1 * s for s in signs)) for signs in itertools.product((1, -1), repeat=n))


@dataclass(frozen=True)
class Row:
    design: str
    tau_max: float
    case: str
    settled_at: float | None  # s
    final_norm: float


def CASES(n: int = 3, noise: float = 1e-3) -> tuple:
    """The exact body, 10% heavier, the 2^n per-axis +-10% errors, measurement noise ``noise``."""
    return (Case("exact"), Case("10% heavier", (1.1,) * n)) + _per_axis(n) + (Case(f"noise {noise:g}", None, noise),)


def robustness(design, tau_max: float, t_final: float = 100.0, dt: float = 1e-3, tol: float = 1e-3,
               cases=None) -> list[Row]:
    """One `Row` per case, for ``design`` at the bound ``tau_max``."""
    nominal = design.plant.numeric_values
    rows = []
    for case in cases or CASES(len(nominal)):
        setup = make_setup(design, t_final=t_final, mode="sampled", dt=dt)
        body = None if case.scale is None else tuple(v * s for v, s in zip(nominal, case.scale))
        tr = simulate(with_true_plant(setup, body=body, tau_max=tau_max, noise=case.noise, tol=tol))
        rows.append(Row(design.name, tau_max, case.name, tr.settled_at, float(np.linalg.norm(tr.x[-1]))))
    return rows


def _cell(r: Row, t_final: float) -> str:
    if r.settled_at is not None:
        return f"{r.settled_at:.1f} s"
    return f"not in {t_final:g} s (\\|x\\| = {r.final_norm:.2g})"  # \\| : a bar inside a Markdown table


def format_table(rows: list[Row], t_final: float) -> str:
    """Markdown: one line per (design, bound), the per-axis cases folded into their worst."""
    head = "| design | bound | exact | 10% heavier | per-axis ±10%, worst of 8 | noise |"
    out = [head, "| --- | --- | --- | --- | --- | --- |"]
    keys = list(dict.fromkeys((r.design, r.tau_max) for r in rows))
    for d, b in keys:
        rs = [r for r in rows if (r.design, r.tau_max) == (d, b)]
        by = {r.case: r for r in rs}
        axis = [r for r in rs if r.case.startswith("per-axis")]
        worst = max(axis, key=lambda r: (r.settled_at is None, r.settled_at or 0.0, r.final_norm))
        noise = next(r for r in rs if r.case.startswith("noise"))
        out.append(f"| {d} | {b:g} N m | {_cell(by['exact'], t_final)} | {_cell(by['10% heavier'], t_final)} | "
                   f"{_cell(worst, t_final)} ({worst.case[9:]}) | {_cell(noise, t_final)} |")
    return "\n".join(out)

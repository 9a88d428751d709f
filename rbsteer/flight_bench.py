"""`rbsteer bench`'s flight-world section (issue 18 §5): every design that steers, and the compositions, in one run.

Each design flies the same runs of `rbsteer sweep --world flight` (seed 0) in its compiled C;
the first ``references`` runs get their own minimum time on their true body (`rbsteer.references`,
solved once for all designs), and each design's settle times are set against them. The two
compositions have targets; today's designs are there for contrast, measured in the same world.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DESIGNS", "TARGETS", "FlightRow", "flight_bench", "format_flight", "as_json"]

#: The compositions first (a name with `FLOAT` after it flies its float build), then today's designs for contrast.
FLOAT = " (float)"
DESIGNS = ("ekf-nmpc-detumble", "ekf-nmpc-detumble-m4f", "ekf-nmpc-detumble-m4f" + FLOAT, "ekf-fast-steering",
           "nmpc-detumble", "fast-steering", "adaptive-steering", "smooth-steering")
#: Issue 18 §5's targets: the fraction settled, the median and 95th percentile of settle time / minimum time;
#: issue 19 §4's for the Cortex-M4F configuration in float.
TARGETS = {"ekf-nmpc-detumble": {"settled": 0.99, "ratio_median": 1.10, "ratio_p95": 1.30},
           "ekf-fast-steering": {"settled": 0.95, "ratio_median": 1.5},
           "ekf-nmpc-detumble-m4f" + FLOAT: {"settled": 0.97}}


@dataclass
class FlightRow:
    design: str
    runs: int
    settled: float
    ratio_median: float | None  # None: more than half the referenced runs did not settle (the ratio is inf)
    ratio_p95: float | None
    references: int
    over_t_final: int  # referenced runs whose minimum time exceeds the run (none can settle)
    non_ok: int
    figures: dict | None  # a composition's: its couplings at 10 s, its slowest steps

    def missed(self) -> list[str]:
        """Each target this row misses, with the figure."""
        out = []
        for key, want in TARGETS.get(self.design, {}).items():
            got = getattr(self, key)
            if key == "settled" and got < want:
                out.append(f"settled {100 * got:.1f}% < {100 * want:g}%")
            elif key != "settled" and (got is None or got > want):
                out.append(f"{key.replace('_', ' ')} {'inf' if got is None else f'{got:.3g}'} > {want:g}")
        return out


def flight_bench(runs: int, references: int, designs=DESIGNS) -> list[FlightRow]:
    """One campaign a design in the flight world (``runs`` runs, references for the first ``references``)."""
    from design.loader import load_design

    from .campaigns import run_campaigns
    from .world import resolve

    w = resolve("flight")
    kw = dict(scheduler="local", samples=runs, seed=0, reference=references, t_final=w["t_final"],
              gyro_dt=w["gyro_dt"], tol=w["tol"], tau_max=w["tau_max"], body_spread=w["body_spread"],
              noise=w["noise"], delay=w["delay"])
    double = [n for n in designs if not n.endswith(FLOAT)]
    single = [n[:-len(FLOAT)] for n in designs if n.endswith(FLOAT)]
    reports = run_campaigns([load_design(n) for n in double], double, **kw)[0] if double else []
    if single:  # the same runs, the composed runner in float (a campaign of its own: its own references)
        floats = run_campaigns([load_design(n) for n in single], single, real="float", **kw)[0]
        for rep in floats:
            rep.design += FLOAT
        reports += floats
    order = {n: i for i, n in enumerate(designs)}
    reports.sort(key=lambda rep: order.get(rep.design, len(order)))
    rows = []
    for rep in reports:
        ref = rep.reference or {}
        rows.append(FlightRow(rep.design, rep.samples, rep.fraction_settled, ref.get("ratio_median"),
                              ref.get("ratio_p95"), ref.get("with_reference", 0), ref.get("over_t_final", 0),
                              rep.bad_rc, rep.figures))
    return rows


def format_flight(rows: list[FlightRow]) -> str:
    def r(v):
        return "inf" if v is None else f"{v:.3g}"

    n = max([20] + [len(row.design) for row in rows])

    lines = [f"the flight world (rbsteer sweep --world flight, seed 0): {rows[0].runs} runs a design, settle time "
             f"against each run's own minimum time for {rows[0].references} of them "
             f"({rows[0].over_t_final} of which need longer than the 60 s run)" if rows else "the flight world: -",
             f"  {'design':<{n}} {'settled':>8} {'median':>7} {'p95':>7} {'non-OK':>7}  targets"]
    for row in rows:
        missed = row.missed()
        verdict = ("missed: " + "; ".join(missed)) if missed else ("met" if row.design in TARGETS else "-")
        lines.append(f"  {row.design:<{n}} {100 * row.settled:7.1f}% {r(row.ratio_median):>7} {r(row.ratio_p95):>7} "
                     f"{row.non_ok:>7}  {verdict}")
        f = row.figures
        if f:
            lines.append(f"  {'':<{n}} couplings within {f['coupling_tol']:.0%} at {f['check_at']:g} s in "
                         f"{100 * f['couplings_within']:.1f}% of runs; slowest steps: estimator "
                         f"{f['estimator_step_max_ns'] / 1e3:.1f} us, controller "
                         f"{f['controller_step_max_ns'] / 1e3:.1f} us (CPU time)")
    return "\n".join(lines)


def as_json(rows: list[FlightRow]) -> list:
    """Each row as a dict; ``real``: the precision of the C it flew (a float row's design name ends in `FLOAT`)."""
    return [dict(row.__dict__, real="float" if row.design.endswith(FLOAT) else "double",
                 targets=TARGETS.get(row.design), missed=row.missed()) for row in rows]

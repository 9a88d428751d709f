"""The NMPC's box QPs through every QP solver CasADi ships, side by side (issue 19 §2: which solver answers inside
its box).

`harness.qp_replay.collect_qps` records the QPs the reference solves in closed loop; `compare` hands each to
CasADi's conic plugins (qrqp, the one the generated C is made of, with the design's own options; DAQP, OSQP
and qpOASES at their defaults with the same tolerance where they take one) and measures, per solver:

- the QPs it reports solved, and of those the answers outside their own box by more than ``box_tol``
  (what rbsteer's `update` must project back today), with the worst violation;
- the objective of its answer, projected onto the box, against the best of all solvers' (the QP is convex:
  a larger value is a worse answer), its worst relative gap;
- the median and worst wall time per solve inside CasADi (``t_wall_total`` of the plugin's stats: the
  solver's own time, not Python's).

HPIPM is not among them: CasADi 3.8.2's hpipm plugin ends the process with a segmentation fault when it is
created for a box QP with no linear constraints and no stage structure (``conic("c", "hpipm", {"h": dense(13,
13), "a": Sparsity(0, 13)})``), where it should raise; it is made for OCP-structured QPs.

A measurement in double on the host, through the plugins' libraries: what it says of a solver's answers holds
for its embedded C build in the same precision only as far as that build is the same code.
``python -m harness.nmpc_qp_solvers [--design D] [--starts N]`` prints the table; docs/nmpc.md quotes it.
"""

from __future__ import annotations

import argparse
import sys
import time

import casadi as ca
import numpy as np

from design.errors import RbsteerError

from .qp_replay import collect_qps

__all__ = ["SOLVERS", "compare", "format_compare", "projection_sweep", "format_sweep", "main"]

#: name -> the plugin's options besides printing (the design's tolerance is added where a solver takes one).
SOLVERS = {
    "qrqp": None,  # the design's own (design.rti.QP_OPTIONS and its tolerances)
    "daqp": {},
    "osqp": {"osqp": {"eps_abs": None, "eps_rel": None, "max_iter": 100000, "polish": True}},
    "qpoases": {"sparse": False, "schur": False},
}


def _options(name, d):
    if name == "qrqp":
        from design.rti import QP_OPTIONS

        return dict(QP_OPTIONS, max_iter=d.qp_max_iter, constr_viol_tol=d.qp_tol, dual_inf_tol=d.qp_tol)
    opts = {"error_on_fail": False}
    if name == "osqp":
        opts["osqp"] = dict(SOLVERS["osqp"]["osqp"], eps_abs=d.qp_tol, eps_rel=d.qp_tol, verbose=False)
    elif name == "qpoases":
        opts.update(SOLVERS["qpoases"], printLevel="none")
    return opts


def _solver(name, d, nw):
    return ca.conic(f"cmp_{name}", name, {"h": ca.Sparsity.dense(nw, nw), "a": ca.Sparsity(0, nw)},
                    _options(name, d))


def _objective(q, x):
    return 0.5 * x @ q["h"] @ x + q["g"] @ x


def compare(design, starts: int = 10, seed: int = 0, spread: float = 1.5, box_tol: float = 1e-9,
            solvers=tuple(SOLVERS)) -> dict:
    """Collect the QPs of ``starts`` closed loops (the design's x0, then states uniform in [-spread, spread]^nx,
    seeded) and solve each with every solver of ``solvers``; returns the figures by solver (see the module doc)."""
    from design.rti import lower_nmpc

    low = lower_nmpc(design)
    rng = np.random.default_rng(seed)
    xs = [tuple(design.x0)] + [tuple(rng.uniform(-spread, spread, design.plant.nx)) for _ in range(starts - 1)]
    qps = [{k: np.asarray(v, float).reshape(np.shape(v)[0], -1) if k == "h" else np.asarray(v, float).ravel()
            for k, v in q.items()} for q in collect_qps(low, xs, design.t_final)]
    nw = low.nw
    built, answers, out = {}, {}, {}
    for name in solvers:
        try:
            built[name] = _solver(name, design, nw)
        except RuntimeError as e:  # a plugin this CasADi build does not load
            out[name] = {"error": str(e).strip().splitlines()[-1]}
    for name, f in built.items():
        rows = []
        for q in qps:
            args = {"h": q["h"], "g": q["g"], "lbx": q["lbx"], "ubx": q["ubx"]}
            if name == "qrqp":
                args["lam_x0"] = q["lam_x0"]
            t0 = time.perf_counter()
            try:
                sol = f(**args)
                stats = f.stats()
            except RuntimeError:
                rows.append((False, None, time.perf_counter() - t0))
                continue
            wall = stats.get("t_wall_total", time.perf_counter() - t0)
            x = np.asarray(sol["x"]).ravel()
            ok = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
            rows.append((ok, x, wall))
        answers[name] = rows
    best = []
    for i, q in enumerate(qps):
        vals = [_objective(q, np.clip(rows[i][1], q["lbx"], q["ubx"])) for rows in answers.values()
                if rows[i][0]]
        best.append(min(vals) if vals else np.nan)
    for name, rows in answers.items():
        solved = [(i, x) for i, (ok, x, _) in enumerate(rows) if ok]
        viol = [float(np.max(np.maximum(np.maximum(qps[i]["lbx"] - x, x - qps[i]["ubx"]), 0.0))) for i, x in solved]
        gaps = [(_objective(qps[i], np.clip(x, qps[i]["lbx"], qps[i]["ubx"])) - best[i]) / max(1.0, abs(best[i]))
                for i, x in solved]
        walls = [w for _, _, w in rows]
        out[name] = {"qps": len(qps), "solved": len(solved), "outside": sum(v > box_tol for v in viol),
                     "worst_violation": max(viol, default=0.0), "worst_gap": max(gaps, default=0.0),
                     "wall_median_us": float(np.median(walls)) * 1e6, "wall_max_us": float(np.max(walls)) * 1e6}
    return {"design": design.name, "starts": starts, "qps": len(qps), "box_tol": box_tol, "solvers": out}


def projection_sweep(design, runs: int = 1000, seed: int = 0, seconds: float = 60.0) -> dict:
    """The answers of the design's QP solver (qrqp or DAQP) that needed a projection onto their box (issue 19 §2),
    counted over ``runs`` closed loops of the flight world (`harness.nmpc_soak.draw_episodes`: the true body within
    10 % of the model's per moment, |x(0)| <= 1.5, gyro noise 1e-3; the reference, the C's operations, with its
    monitor): the QPs, those refused, those the solver called solved with a bound violation above 1e-9 before
    `update` projected them, split into the first sample's (cold) and the later ones, those above the solver's
    own tolerance (``qp_tol`` in the plan's units: times the largest of the whitened form's scales), the worst
    violation, and the runs with at least one above 1e-9."""
    from design.rti import closed_loop, lower_nmpc

    from .nmpc_soak import draw_episodes

    low = lower_nmpc(design)
    p = np.asarray(design.vector_defaults, float)
    scale = (max(float(v) for v in design.qp_scale(list(p))) if design.qp_form == "whitened" else 1.0)
    tol = design.qp_tol * scale
    qps = refused = cold = later = hit = above_tol = 0
    worst = 0.0
    for body, x0, s in draw_episodes(design, runs, 0.1, 1.5, seed):
        seen: list = []
        run = closed_loop(low, x0, seconds, params=p, true_params=body, noise=1e-3, seed=s % 2**32,
                          on_qp=lambda h, viol, seen=seen: seen.append(viol))
        first = min(run.taken[0] + 1, design.cold_iterations, len(seen))
        over = [v is not None and v > 1e-9 for v in seen]
        qps += len(seen)
        refused += sum(v is None for v in seen)
        cold += sum(over[:first])
        later += sum(over[first:])
        hit += any(over)
        above_tol += sum(v is not None and v > tol for v in seen)
        worst = max([worst] + [v for v in seen if v is not None])
    return {"design": design.name, "solver": design.qp_solver, "runs": runs, "seconds": seconds, "qps": qps,
            "refused": refused, "projected_cold": cold, "projected_later": later, "runs_with_one": hit,
            "worst_violation": worst, "tolerance": tol, "above_tolerance": above_tol}


def format_sweep(r: dict) -> str:
    return (f"{r['design']}: {r['runs']} closed loops of the flight world ({r['seconds']:g} s), {r['qps']} QPs: "
            f"{r['solver']} called {r['projected_cold'] + r['projected_later']} solved outside their box by more than "
            f"1e-9 (projected by the step: {r['projected_cold']} on a cold first sample, {r['projected_later']} later; "
            f"worst by {r['worst_violation']:.3g}; in {r['runs_with_one']} of the runs), {r['above_tolerance']} by "
            f"more than its tolerance {r['tolerance']:.3g}; {r['refused']} refused")


def format_compare(r: dict) -> str:
    lines = [f"{r['design']}: {r['qps']} QPs from {r['starts']} closed loops (answers outside the box by more than "
             f"{r['box_tol']:g}; objective gap of the answer projected onto the box, relative to the best)"]
    for name, s in r["solvers"].items():
        if "error" in s:
            lines.append(f"  {name}: not loaded ({s['error']})")
            continue
        lines.append(f"  {name}: solved {s['solved']} of {s['qps']}; outside the box {s['outside']} (worst by "
                     f"{s['worst_violation']:.3g}); worst objective gap {s['worst_gap']:.3g}; solve median "
                     f"{s['wall_median_us']:.1f} us, max {s['wall_max_us']:.1f} us")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.nmpc_qp_solvers", description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="nmpc-detumble-m4f", help="an NMPC built-in (default nmpc-detumble-m4f)")
    ap.add_argument("--starts", type=int, default=10, help="closed loops whose QPs are compared (default 10)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sweep", type=int, default=0, metavar="RUNS",
                    help="also count the design's QP solver's answers outside their box over RUNS closed loops of "
                         "the flight world")
    a = ap.parse_args(argv)
    from design.library import builtin
    from design.nmpc import Nmpc

    try:
        d = builtin(a.design)
        if not isinstance(d, Nmpc) or a.starts < 1:
            raise RbsteerError(f"--design {a.design} is not an NMPC design, or --starts is below 1")
        print(format_compare(compare(d, a.starts, a.seed)))
        if a.sweep > 0:
            print(format_sweep(projection_sweep(d, a.sweep, a.seed)))
    except RbsteerError as e:
        print(f"python -m harness.nmpc_qp_solvers: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

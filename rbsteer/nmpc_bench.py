"""`rbsteer bench`'s NMPC section: the torque-limit targets, measured side by side in one run.

- the minimum time from each design's x0 on its plant at its bound (`rbsteer.mintime`, computed here, once
  a plant and start): x0 = (0.5, 0.5, 0.5) at |tau| <= 50 N m for the detumble, Betts' 150-degree slew
  for nmpc-reorient;
- each NMPC design's closed loop in its generated C (host, double, sample 0.2 s, the plant by
  RK4 with 20 sub-steps): the time from which it is settled (its `design.settle.Settle` groups: |x| <
  1e-3 for the detumble, attitude error < 0.1 degree and |x| < 1e-3 rad/s for the slew), and its
  ratio to the minimum time (targets: 1.02 for nmpc-detumble, 1.10 for the Cortex-M4F configuration
  and for nmpc-reorient, issue 20 §4);
- the C step's time on this machine after the first sample: median and 99th percentile over
  every step of ``runs`` closed loops (targets 0.5 ms and 1 ms), the worst seen, the first
  sample apart, and the caps that bound the worst case; as wall time and as the thread's
  CPU time (a shared machine's preemption inflates the first, not the second);
- the Cortex-M4F configuration's image on the target (`harness.nmpc_target`: code, RAM with
  the step's stack; targets 256 KB and 64 KB), where the cross tools are installed;
- the long QP replay (`harness.qp_replay.corpus_replay`): every QP of 40 closed loops from random
  starts through the design's generated QP solver (qrqp or DAQP) under AddressSanitizer, each answer against
  the reference's;
- at ten times the bound (|tau| <= 500 N m, the default gains otherwise: issue 20, a changed bound needs no
  retuning): the minimum time and each detumble design's closed loop (its reference, the C's operations),
  target 1.15;
- the QP solvers side by side (`harness.nmpc_qp_solvers.compare`, issue 19 §2): the QPs of ``solver_starts``
  closed loops of each detumble design through CasADi's qrqp, DAQP, OSQP and qpOASES: answers outside their
  box, the objective against the best, the solve times (the solvers' own, one after another in one process);
- the QP solver's answers outside their box over ``projection_runs`` closed loops of the flight world
  (`harness.nmpc_qp_solvers.projection_sweep`, issue 19 §2; the detumble design validated in float);
- the float QP (`harness.qp_replay.float_agreement`, issue 19 §3; a design validated in float): the same
  QPs through its generated QP solver built in float against the double reference, the error against cond(H) u;
- the soak (`harness.nmpc_soak`, issue 22; the detumble designs, whose flight world it is): ``soak_episodes``
  episodes of 60 s in the flight world,
  the design with its monitor and without, side by side on the same episodes; targets: no episode
  ends with more energy than it started with, 0 torques not finite, 0 codes but OK, and no warm or
  fallback step slower than the slowest cold one (the header's worst case).

What a clock measures runs alone, one design after another: the closed loops' step times, the QP solvers'
comparison, and each soak (its step times). What none does runs side by side on the machine's cores first
(`design.parallel`): the minimum times, the programs' builds, the images on the target, the runs at ten times
the bound and the QP replays.
"""

from __future__ import annotations

import numpy as np

from design.rigid_body import rigid_body

from .mintime import min_time

__all__ = ["nmpc_bench", "format_nmpc"]

#: The ratio to the minimum time each configuration is held to: by design, else by target.
TARGET_RATIO = {"nmpc-reorient": 1.10, "host": 1.02, "cortex-m4f": 1.10}
#: The plant of the detumble world (the rates alone, `design.rigid_body.rigid_body`'s name): the bound sweep
#: and the soak serve its designs.
RATE_PLANT = rigid_body().name
#: The QP replay's random starts, uniform in [-spread, spread] per state, by plant (default 1.5, the rates'
#: flight world): the attitude plant's any attitude (|s_i| <= 1: up to 240 degrees the long way round, 4 atan
#: sqrt(3)) and small rates, so that its slews stay within t_cap (at 1.5 rad/s Betts' body needs minutes to
#: stop, and the monitor hands over).
REPLAY_SPREAD = {"rigid-body-attitude": (1.0, 1.0, 1.0, 0.02, 0.02, 0.02)}
#: Ten times the bound, its target ratio (issue 20 §3), and how long the closed loop runs.
BOUND, BOUND_RATIO, BOUND_T_FINAL = 500.0, 1.15, 15.0



def _retry(caps: dict) -> str:
    """The cold sample's retry, as the report says it (`design.nmpc.Nmpc.cold_retry`)."""
    r = caps.get("cold_retry", 1.0)
    n = 2 * caps["cold_iterations"]
    return "" if r <= 1 else f", {n} when that plan misses rest: the retry from a {r:g}x guess"

def nmpc_bench(designs, runs: int = 5, soak_episodes: int = 1000, replay_starts: int = 40,
               solver_starts: int = 20, projection_runs: int = 1000) -> dict:
    import tempfile
    from pathlib import Path

    from design.parallel import ordered_map
    from harness.nmpc import bench_nmpc, build_bench_nmpc
    from harness.nmpc_soak import build_soak
    from harness.target import missing_tools

    from . import progress

    plant = rigid_body()
    problems = {(plant.name, plant.numeric_values, tuple(plant.x0), 50.0, None): (plant, plant.x0, 50.0, None)}
    for d in designs:  # each design's problem, body and all
        bound = float(d.default_gains["tau_max"])
        problems.setdefault(_problem(d), (d.plant, d.x0, bound, d.setpoint))
    on_target = [d for d in designs if d.target == "cortex-m4f"] if not missing_tools() else []
    rate = [d for d in designs if d.plant.name == RATE_PLANT]
    soaks = [(d, monitor) for d in rate if d.fallback is not None and soak_episodes for monitor in (True, False)]
    with tempfile.TemporaryDirectory() as tmp, progress.steps(3, "nmpc"):
        # What no clock measures runs side by side first, on every core, the longest first: the minimum
        # times, the step programs' and the soaks' builds, the images on the target, the runs at ten times
        # the bound and the QP replays. Then what a clock measures, alone: each step's timing, each soak.
        tasks = ([lambda pr=pr: min_time(pr[0], pr[1], pr[2], intervals=200, target=pr[3]).t_min
                  for pr in problems.values()]
                 + [lambda d=d, i=i: build_bench_nmpc(d, Path(tmp) / f"bench-{i}") for i, d in enumerate(designs)]
                 + [lambda d=d, m=m, i=i: build_soak(d, Path(tmp) / f"soak-{i}", m) for i, (d, m) in enumerate(soaks)]
                 + [lambda d=d: _on_target(d) for d in on_target] + [lambda: _at_bound(rate, plant) if rate else None]
                 + [lambda d=d: _replay(d, replay_starts, REPLAY_SPREAD.get(d.plant.name, 1.5)) for d in designs]
                 + [lambda d=d: _conditioning(d) for d in designs])
        # seconds, roughly, as measured: a minimum time 1 to 5, a build 3 to 8, an image on QEMU 17, a replay's
        # start 2 to 4
        costs = ([1.0 + 3.0 * (len(pr[1]) > 3) for pr in problems.values()]
                 + [3.0 + d.horizon * d.plant.nx / 20 for d in designs] + [8.0] * len(soaks)
                 + [17.0 * len(d.precisions) for d in on_target]
                 + [4.0] + [replay_starts * (2.0 + d.horizon * d.plant.nx / 20) for d in designs]
                 + [1.0 + d.horizon * d.plant.nx / 40 for d in designs])
        progress.step(f"{len(tasks)} minimum times, builds, images and replays, side by side", weight=2)
        done = iter(ordered_map(tasks, costs=costs))
        progress.step("the step times and the soaks, one after another")
        t_mins = {k: next(done) for k in problems}
        benches = [next(done) for _ in designs]
        soak_exes = [next(done) for _ in soaks]
        images = {d.name: next(done) for d in on_target}
        out = {"t_min": next(iter(t_mins.values())), "designs": []}
        for d, exe in zip(designs, benches):
            out["designs"].append(_entry(d, bench_nmpc(d, runs=runs, exe=exe), t_mins[_problem(d)], runs))
            out["designs"][-1].update(images.get(d.name, {}))
        out["bound"] = next(done)
        out["qp_replay"] = [next(done) for _ in designs]
        for e in out["designs"]:
            e["qp"] = next(done)
        out["qp_solvers"] = [_solvers(d, solver_starts) for d in rate] if solver_starts else []
        out["float_qp"] = [_float_qp(d, solver_starts) for d in designs if "float" in d.precisions and solver_starts]
        out["projections"] = [projection_sweep(d, projection_runs) for d in rate
                              if "float" in d.precisions and projection_runs]
        out["soak"] = [_soak(d, soak_episodes, m, exe) for (d, m), exe in zip(soaks, soak_exes)]
    return out


def _problem(d) -> tuple:
    """The minimum-time problem of ``d``: its plant (body and all), start, bound and set point."""
    return (d.plant.name, d.plant.numeric_values, tuple(d.x0), float(d.default_gains["tau_max"]), d.setpoint)


def _entry(d, r: dict, t_min: float, runs: int) -> dict:
    """A design's row: its closed loop's settle time against ``t_min`` and its C step's times (`bench_nmpc`'s
    ``r``)."""
    rest = np.asarray(r["rest_ns"]) / 1e6  # ms
    cpu = np.asarray(r["rest_cpu_ns"]) / 1e6
    settle = float(np.median(r["settle"])) if all(s > 0 for s in r["settle"]) else None
    return {
        "design": d.name, "target": d.target, "horizon": d.horizon, "settle_s": settle, "t_min": t_min,
        "plant": d.plant.name, "x0": list(d.x0), "tau_max": float(d.default_gains["tau_max"]),
        "settled": " and ".join(g.text for g in d.settle),
        "ratio": None if settle is None else settle / t_min,
        "target_ratio": TARGET_RATIO.get(d.name, TARGET_RATIO.get(d.target)),
        "step_median_ms": float(np.median(rest)), "step_p99_ms": float(np.percentile(rest, 99)),
        "step_max_ms": float(rest.max()), "first_ms": float(np.median(r["first_ns"]) / 1e6),
        "cpu_median_ms": float(np.median(cpu)), "cpu_p99_ms": float(np.percentile(cpu, 99)),
        "cpu_max_ms": float(cpu.max()),
        "caps": {"cold_iterations": d.cold_iterations, "iterations": d.iterations, "qp_max_iter": d.qp_max_iter,
                 "qp_solver": d.qp_solver, "cold_retry": d.cold_retry},
        "runs": runs,
    }


def _conditioning(d) -> dict:
    """`design.rti.qp_conditioning` of ``d`` along its reference run (no clock: it runs side by side)."""
    from design.rti import lower_nmpc, qp_conditioning

    return qp_conditioning(lower_nmpc(d))


def _on_target(d) -> dict:
    """The Cortex-M4F configuration on the target (`harness.nmpc_target`) in each precision it is validated in:
    its image's lines (sizes, RAM, and in float the float budget), its closed loop's result and its instructions
    per step."""
    from harness.nmpc_target import run_nmpc_target

    lines, ok = [], True
    for real in d.precisions:
        res = run_nmpc_target(d, "cortex-m4f", real=real)
        modes = {m.mode: m for m in res.modes}
        lines += [ln for ln in modes["image"].output.splitlines() if not ln.endswith(" failed")]
        lines += [f"closed loop ({real}) on the target: "
                  + "; ".join(ln for ln in modes["closed-loop"].output.splitlines()[:2])]
        lines += [ln for ln in modes["count"].output.splitlines() if not ln.endswith(" failed")]
        ok &= res.ok
    return {"m4f_image": lines, "m4f_ok": ok}


def _at_bound(designs, plant) -> dict:
    """The closed loops at |tau| <= `BOUND` with the default gains but tau_max, against the minimum time there."""
    from design.rti import closed_loop, lower_nmpc

    t_min = min_time(plant, plant.x0, BOUND, radius=1e-3, intervals=200).t_min
    rows = []
    for d in designs:
        p = np.array(d.vector_defaults, float)
        p[list(d.vector_names).index("tau_max")] = BOUND
        r = closed_loop(lower_nmpc(d), d.x0, BOUND_T_FINAL, params=p)
        norms = np.linalg.norm(r.x, axis=1)
        above = np.flatnonzero(~(norms < 1e-3))
        settle = None if above.size and above[-1] == len(norms) - 1 else float(r.t[above[-1] + 1] if above.size else 0)
        rows.append({"design": d.name, "settle_s": settle, "ratio": None if settle is None else settle / t_min})
    return {"tau_max": BOUND, "t_min": t_min, "target_ratio": BOUND_RATIO, "designs": rows}


def projection_sweep(d, runs: int) -> dict:
    from harness.nmpc_qp_solvers import format_sweep
    from harness.nmpc_qp_solvers import projection_sweep as sweep

    r = sweep(d, runs)
    return dict(r, text=format_sweep(r))


def _float_qp(d, starts: int) -> dict:
    from harness.qp_replay import float_agreement

    return float_agreement(d, starts=starts)


def _solvers(d, starts: int) -> dict:
    from harness.nmpc_qp_solvers import compare, format_compare

    r = compare(d, starts=starts)
    return dict(r, text=format_compare(r))


def _soak(d, episodes: int, monitor: bool, exe=None) -> dict:
    from harness.nmpc_soak import format_soak, soak_nmpc

    r = soak_nmpc(d, episodes=episodes, monitor=monitor, exe=exe)
    return {"design": d.name, "monitor": monitor, "episodes": r.episodes, "seconds": r.seconds,
            "spun_up": r.spun_up, "worst_energy_ratio": r.worst_ratio, "quiet": r.quiet, "non_finite": r.non_finite,
            "non_ok": r.non_ok, "handed_over": r.handed if monitor else None, "settled": r.settled,
            "step_ms": {k: {"count": t[0], "p50": t[1] / 1e6, "p99": t[2] / 1e6, "max": t[3] / 1e6}
                        for k, t in r.times.items()},
            "worst_case_true": r.worst_case_true, "targets_met": r.targets_met if monitor else None,
            "text": format_soak(r)}


def _replay(d, starts: int, spread) -> dict:
    from harness.build import HarnessBuildError, find_compiler, supports
    from harness.qp_replay import corpus_replay

    try:
        if not supports(find_compiler(), "-fsanitize=address"):
            return {"design": d.name, "skipped": "the C compiler has no AddressSanitizer"}
        return corpus_replay(d, starts=starts, spread=spread)
    except HarnessBuildError as exc:
        return {"design": d.name, "skipped": str(exc)}


def format_nmpc(rep: dict) -> str:
    lines = [f"NMPC at the torque limit (x0 = (0.5, 0.5, 0.5), |tau| <= 50 N m, sample 0.2 s); minimum time "
             f"{rep['t_min']:.4f} s (rbsteer mintime, 200 intervals, this run)"]
    for e in rep["designs"]:
        ratio = "not settled" if e["ratio"] is None else f"{e['settle_s']:.1f} s = {e['ratio']:.4f} x t_min"
        if e.get("plant", RATE_PLANT) != RATE_PLANT:  # its own problem: say which
            lines.append(f"  {e['design']} on {e['plant']} from x0 = ({', '.join(f'{v:.6g}' for v in e['x0'])}), "
                         f"|tau| <= {e['tau_max']:g} N m: minimum time {e['t_min']:.4f} s (rbsteer mintime, 200 "
                         "intervals, this run)")
        lines.append(f"  {e['design']} (N = {e['horizon']}, {e['target']}): "
                     f"{e.get('settled', '|x| < 1e-3')} from {ratio} (target {e['target_ratio']:.2f} x)")
        c = e["caps"]
        lines.append(f"    C step, double, host, after the first sample ({e['runs']} runs): wall median "
                     f"{e['step_median_ms']:.3f} ms, p99 {e['step_p99_ms']:.3f} ms, max {e['step_max_ms']:.3f} ms; "
                     f"thread CPU median {e['cpu_median_ms']:.3f} ms, p99 {e['cpu_p99_ms']:.3f} ms, max "
                     f"{e['cpu_max_ms']:.3f} ms")
        lines.append(f"    first sample {e['first_ms']:.2f} ms; worst case bounded by {c['iterations']} QP(s) per "
                     f"sample ({c['cold_iterations']} cold{_retry(c)}) of at most {c['qp_max_iter']} "
                     f"{c.get('qp_solver', 'qrqp')} iterations")
        q = e.get("qp")
        if q:
            bound = (f"the whitened QP's bound 1 + (rho + eps)/mu = {q['bound']:.6g}" if q["bound"] is not None
                     else "the plain QP: no bound")
            lines.append(f"    QP Hessian along the reference run: cond max {q['cond_max']:.3g}, median "
                         f"{q['cond_median']:.3g} over {q['qps']} QPs ({bound}); answers "
                         f"{c.get('qp_solver', 'qrqp')} called solved that "
                         f"needed a projection onto their bounds: {q['projected_cold']} of the {q['cold_qps']} cold "
                         f"QPs, {q['projected_later']} of the {q['qps'] - q['cold_qps']} later; {q['refused']} "
                         "refused")
        for line in e.get("m4f_image", []):
            lines.append(f"    on target: {line.strip()}")
    b = rep.get("bound")
    if b:
        lines.append(f"  at |tau| <= {b['tau_max']:g} N m, the default gains otherwise: minimum time to |x| <= 1e-3 "
                     f"{b['t_min']:.3f} s; the closed loops (the reference, the C's operations):")
        for e in b["designs"]:
            got = "not settled" if e["ratio"] is None else f"{e['settle_s']:.1f} s = {e['ratio']:.3f} x t_min"
            lines.append(f"    {e['design']}: |x| < 1e-3 from {got} (target {b['target_ratio']:.2f} x)")
    for r in rep.get("qp_replay", []):
        if "skipped" in r:
            lines.append(f"  QP replay, {r['design']}: skipped ({r['skipped']})")
            continue
        verdict = "clean" if not r["report"] and r["returncode"] == 0 else f"FAILED: {r['report'] or r['returncode']}"
        lines.append(f"  QP replay, {r['design']}: {r['qps']} QPs of {r['starts']} closed loops through the generated "
                     f"{r.get('solver', 'qrqp')} under AddressSanitizer: {verdict}; {r['answered']} answered, "
                     f"{r['differ']} differ from "
                     f"the reference, {r['success_nonfinite']} 'success' with a non-finite x (refused by the step); "
                     f"{r['collect_s']:.0f} s collecting, {r['replay_s']:.0f} s building and replaying")
    for r in rep.get("qp_solvers", []):
        lines += ["  QP solvers, " + ln.strip() if i == 0 else "    " + ln.strip()
                  for i, ln in enumerate(r["text"].splitlines())]
    for r in rep.get("projections", []):
        lines.append("  the QP solver over the flight world, " + r["text"])
    for r in rep.get("float_qp", []):
        lines.append(f"  QP in float, {r['design']}: {r['qps']} QPs of {r['starts']} closed loops through the "
                     f"generated {r.get('solver', 'qrqp')} built in float against the double reference: "
                     f"{r['both_solved']} solved by both, "
                     f"{r['outside']} of those outside their box in double (no answer), {r['same_active_set']} on "
                     f"the same active set, where the worst relative error is {r['worst_rel_error']:.3g} = "
                     f"{r['worst_ratio']:.3g} cond(H) u (u = 2^-24, cond(H) at most {r['cond_max']:.4g}; the "
                     f"tolerance: n = {r['n']} cond(H) u); {r['differ']} on another active set or refused by one")
    for r in rep.get("soak", []):
        lines.append("  " + r["text"])
    return "\n".join(lines)

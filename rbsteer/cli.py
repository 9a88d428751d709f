"""The `rbsteer` command line: argparse only; each subcommand calls library functions."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys

from rbsteer import __version__

__all__ = ["main", "build_parser", "parse_args"]

DEFAULT_OUT = "generated_c"
#: --dt's default for the closed-form designs (an NMPC design runs at its own sample period)
DEFAULT_DT = 1e-3
#: rbsteer.campaign.MAX_DELAY, here so that building the parser imports no CasADi (a test ties them)
MAX_DELAY = 1000
#: bench.c keeps at most this many timing runs
MAX_BENCH_RUNS = 64


def _designs(args):
    from design.loader import load_designs

    return load_designs(args.design, args.load_timeout, on_stuck=_give_up)


def _verify(args) -> int:
    from design.report import markdown, table, to_json
    from design.verify import explanations, verify

    claims = verify(_designs(args))
    if args.report:
        from codegen.atomic import write_text

        write_text(args.report, markdown(claims, explanations()))
    print(to_json(claims) if args.json else table(claims))
    return 1 if any(c.requirement and c.verdict == "fails" for c in claims) else 0


def _generate(args) -> int:
    from codegen.generate import check, generate
    from design.library import ALL

    designs = _designs(args)
    if args.out is None:
        user = [d.name for d in designs if d.name not in ALL]
        if user:
            return _fail(f"design {user[0]} is from a file: pass --out DIR ({DEFAULT_OUT}/ holds the committed C "
                         "of the built-in designs only)")
        args.out = DEFAULT_OUT
    if args.check:
        res = check(designs, args.out, args.method)
        for label, names in (("differs", res.differ), ("missing", res.missing), ("stale", res.stale)):
            for name in names:
                print(f"{label}: {args.out}/{name}")
        print(f"generate --check: {'up to date' if res.ok else 'out of date'} ({args.out})")
        return 0 if res.ok else 1
    files = generate(designs, args.out, args.method, force=args.force)
    from codegen.context import design_ledger
    from design.report import verdict_line

    for d in designs:
        print(verdict_line(d.name, design_ledger(d)))
    print(f"wrote {len(files)} files to {args.out}")
    return 0


def _harness(args) -> int:
    from harness.run import run_harness

    if args.target:
        return _harness_target(args)
    from harness.nmpc import run_nmpc_harness

    failed = False
    for d in _designs(args):
        for real in args.real:
            if getattr(d, "kind", "") == "nmpc":
                if real not in d.precisions:
                    print(f"== {d.name} ({real}) ==\nnot built: {d.name} is validated in "
                          f"{', '.join(d.precisions)} only, and its C refuses a {real} build (see its header)")
                    continue
                res = run_nmpc_harness(d, real, sanitize=args.sanitize)
            else:
                res = run_harness(d, real, args.method, sanitize=args.sanitize)
            print(f"== {d.name} ({real}) ==")
            for m in res.modes:
                print(m.output)
            failed |= not res.ok
    return 1 if failed else 0


def _harness_target(args) -> int:
    from harness.nmpc_target import run_nmpc_target
    from harness.target import run_target_harness

    if args.real != ["double"]:  # main() fills in ["double"] when --real is not given
        return _fail("--target builds each design in its own precision (float; an NMPC design: double): no --real")
    passed = failed = 0
    for d in _designs(args):
        if getattr(d, "kind", "") == "nmpc":
            res = run_nmpc_target(d, args.target)
        else:
            res = run_target_harness(d, args.target, method=args.method)
        print(f"== {d.name} ({res.real}) ==")
        for m in res.modes:
            print(m.output)
        passed, failed = passed + res.passed, failed + res.failed + (not res.ok and not res.failed)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


def _build(args) -> int:
    from rbsteer.pipeline import build

    return build(args.out, args.method, args.real)


def _one_design(args):
    from design.loader import load_design

    return load_design(args.design, args.load_timeout, on_stuck=_give_up)


def _simulate_nmpc(args, d) -> int:
    from rbsteer.nmpc_sim import simulate_nmpc
    from rbsteer.simulate import parse_gains, parse_vector

    if args.mode == "continuous" or args.xi0 or args.delay or args.plot or args.csv:
        return _fail(f"design {d.name} is an NMPC controller: it runs sampled only, and --xi0, --delay, --plot "
                     "and --csv are for the closed-form designs")
    r = simulate_nmpc(d, x0=parse_vector(args.x0, d.plant.nx, "--x0"),
                      plant_params=parse_vector(args.inertia, len(d.plant.params), "--inertia"),
                      gains=parse_gains(args.gains, d), t_final=args.t_final, dt=args.dt,
                      body=parse_vector(args.body, len(d.plant.params), "--body"), tau_max=args.tau_max,
                      noise=args.noise, seed=args.seed, tol=args.tol)
    names = ", ".join(f"{s.name} = {v:.6g} {s.unit}" for s, v in zip(d.plant.states, r.run.x[-1]))
    print(f"{d.name}, sampled every {r.dt:g} s, t = {r.run.t[-1]:g} s: {names}; peak |tau| = "
          f"{float(abs(r.run.tau).max()):.6g}, {sum(r.run.taken)} QPs")
    settled = "never (not by the end)" if r.settled_at is None else f"at t = {r.settled_at:g} s"
    print(f"  |x| < {r.tol:g} from then to the end: {settled}")
    return 0


def _simulate(args) -> int:
    from rbsteer.simulate import make_setup, parse_gains, parse_vector, simulate, with_true_plant, write_csv

    d = _one_design(args)
    if getattr(d, "kind", "") == "nmpc":
        return _simulate_nmpc(args, d)
    if args.dt is None:
        args.dt = DEFAULT_DT
    if args.mode is None:
        args.mode = "continuous"
    setup = make_setup(
        d, x0=parse_vector(args.x0, d.plant.nx, "--x0"), xi0=parse_vector(args.xi0, len(d.xi_names), "--xi0"),
        plant_params=parse_vector(args.inertia, len(d.plant.params), "--inertia"), gains=parse_gains(args.gains, d),
        t_final=args.t_final, mode=args.mode, dt=args.dt)
    setup = with_true_plant(setup, body=parse_vector(args.body, len(d.plant.params), "--body"),
                            tau_max=args.tau_max, noise=args.noise, seed=args.seed, tol=args.tol, delay=args.delay)
    traj = simulate(setup)
    if args.plot:
        from rbsteer.plots import plot_trajectory

        plot_trajectory(traj, args.plot)
    if args.csv:
        write_csv(traj, args.csv)
    names = ", ".join(f"{s.name} = {v:.6g} {s.unit}" for s, v in zip(d.plant.states, traj.x[-1]))
    print(f"{d.name}, {setup.mode}, t = {traj.t[-1]:g} s: {names}; V = {traj.V[-1]:.6g} "
          f"(from {traj.V[0]:.6g})")
    settled = "never (not by the end)" if traj.settled_at is None else f"at t = {traj.settled_at:g} s"
    print(f"  |x| < {traj.tol:g} from then to the end: {settled}")
    return 0


def _figures(args) -> int:
    from rbsteer.figures import write_figures

    for path in write_figures(args.out):
        print(f"wrote {path}")
    return 0


def _sweep(args) -> int:
    import json

    from design.library import ALL
    from rbsteer.campaign import format_report, run_campaigns, supports
    from rbsteer.simulate import parse_vector

    if args.out and len(args.design) != 1:
        return _fail("--out writes one design's runs: give one --design with it")
    names = args.design or list(ALL)  # an NMPC design is skipped, named, by the campaign
    designs = _designs(args)
    scheduler = args.scheduler or ("local" if args.backend == "c" else "threads")
    if args.workers and scheduler != "local":
        return _fail("--workers sizes the LocalCluster started here (--scheduler local)")
    bodies = [parse_vector(args.body, len(d.plant.params), "--body") if supports(d) is None else None
              for d in designs]
    reports, skipped = run_campaigns(
        designs, names, bodies, scheduler=scheduler, workers=args.workers, samples=args.samples,
        radius=args.radius, seed=args.seed, t_final=args.t_final, dt=DEFAULT_DT if args.dt is None else args.dt,
        tol=args.tol, tau_max=args.tau_max,
        body_spread=args.body_spread, noise=args.noise, delay=args.delay, backend=args.backend,
        progress=not args.json, out=args.out,
        on_report=None if args.json else lambda r: print(format_report(r) + "\n", flush=True))
    if args.json:
        one = len(args.design) == 1 and not skipped
        print(json.dumps(reports[0].as_dict() if one else {"reports": [r.as_dict() for r in reports],
                                                           "skipped": skipped}, indent=2))
        return 0
    for name, why in skipped.items():
        print(f"skipped {name}: {why}")
    return 0


def _mintime(args) -> int:
    import json

    from design.rigid_body import rigid_body
    from rbsteer.mintime import min_time
    from rbsteer.simulate import parse_vector

    plant = rigid_body(parse_vector(args.inertia, 3, "--inertia"))
    x0 = parse_vector(args.x0, plant.nx, "--x0") or plant.x0
    res = min_time(plant, x0, args.tau_max, radius=args.radius, intervals=args.intervals)
    if args.plot:
        from rbsteer.plots import plot_mintime

        plot_mintime(res, plant, args.plot)
    if args.json:
        print(json.dumps(res.as_dict(), indent=2))
        return 0
    target = f"|x| <= {args.radius:g} rad/s" if args.radius > 0 else "the origin"
    print(f"minimum time to {target} from x0 = {tuple(x0)} at |tau| <= {args.tau_max:g} N m: {res.t_min:.6f} s "
          f"({args.intervals} intervals, {res.converged} of {res.guesses} initial guesses converged)")
    for name, times in res.switches_by_input.items():
        print(f"  {name} switches at: {', '.join(f'{t:.4f}' for t in times) or 'never'} s")
    print(f"  end-point error (CVODES on the optimal input): {res.end_error:.3g} rad/s")
    return 0


def _robustness(args) -> int:
    import json
    from dataclasses import asdict

    from design.loader import load_designs
    from rbsteer.nmpc_sim import robustness_nmpc
    from rbsteer.robustness import format_table, robustness

    rows = []
    for d in load_designs(args.design or ["nmpc-detumble", "fast-steering", "smooth-steering"]):
        for bound in args.tau_max or [50.0, 500.0]:
            if getattr(d, "kind", "") == "nmpc":
                rows += robustness_nmpc(d, bound, t_final=args.t_final, tol=args.tol)
            else:
                rows += robustness(d, bound, t_final=args.t_final, dt=args.dt, tol=args.tol)
    print(json.dumps([asdict(r) for r in rows], indent=2) if args.json else format_table(rows, args.t_final))
    return 0


def _bench(args) -> int:
    import json
    import tempfile
    from pathlib import Path

    from harness.bench import as_json, bench_design, format_report, latency
    from rbsteer.nmpc_bench import format_nmpc, nmpc_bench

    results = []
    designs = _designs(args)
    nmpc = [d for d in designs if getattr(d, "kind", "") == "nmpc"]
    with tempfile.TemporaryDirectory() as tmp:
        for d in (d for d in designs if d not in nmpc):
            for method in ("rk4", "euler"):
                results.append(bench_design(d, method, Path(tmp) / f"{d.name}-{method}", calls=args.calls,
                                            runs=args.runs, callgrind=not args.no_callgrind))
        lat = latency(args.latency_runs, Path(tmp)) if args.latency_runs else None
    rep = nmpc_bench(nmpc, runs=args.runs) if nmpc else None
    camp = []
    if args.campaign_runs:
        from rbsteer import campaign_bench

        names = [n for n in args.design if n in campaign_bench.DESIGNS] if args.design else campaign_bench.DESIGNS
        if names:
            camp = campaign_bench.bench_campaigns(names, args.campaign_runs, args.campaign_repeats)
    from rbsteer.campaign_bench import as_json as campaign_json
    from rbsteer.campaign_bench import format_rows

    if args.json:
        print(json.dumps({**as_json(results, lat), "campaign": campaign_json(camp), "nmpc": rep}, indent=2))
    else:
        parts = (format_report(results, lat) if results else "", format_rows(camp), rep and format_nmpc(rep))
        print("\n\n".join(t for t in parts if t))
    return 0


def _give_up(message: str) -> None:
    """End the process now with ``message`` as its one line: for code that will not stop any other way."""
    _fail(message)
    sys.stderr.flush()
    os._exit(2)


def _fail(message: str) -> int:
    """Print ``message`` as one line, ``rbsteer: error: ...`` (its lines joined), and return 2."""
    text = " / ".join(part.strip() for part in str(message).splitlines() if part.strip())
    print(f"rbsteer: error: {text}", file=sys.stderr)
    return 2


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other rbsteer error (no usage block)."""

    def error(self, message):
        # "argument --seed: --seed must be >= 0, got -1" -> "--seed must be >= 0, got -1"
        sys.exit(_fail(re.sub(r"^argument (\S+): (?=\1 )", "", message)))


def _int_arg(p, name: str, least: int, most: int | None = None, **kw):
    """An integer option whose bounds are checked while parsing, so a bad value is a usage error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"{name} must be >= {least}, got {value}")
        if most is not None and value > most:
            raise argparse.ArgumentTypeError(f"{name} must be <= {most}, got {value}")
        return value

    p.add_argument(name, type=parse, **kw)


def _positive_arg(p, name: str, **kw):
    """A float option that must be finite and > 0, checked while parsing."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{name} must be finite and > 0, got {text}")
        return value

    p.add_argument(name, type=parse, **kw)


def _load_timeout_arg(p):
    from design.loader import DEFAULT_LOAD_TIMEOUT

    _positive_arg(p, "--load-timeout", default=DEFAULT_LOAD_TIMEOUT, metavar="S",
                  help=f"seconds a design file may take to load (default {DEFAULT_LOAD_TIMEOUT:g})")


def _design_arg(p):
    p.add_argument("--design", action="append", metavar="NAME_OR_FILE", default=[],
                   help="built-in design name or design file (repeatable; default: every built-in)")
    _load_timeout_arg(p)


def _run_args(p, what: str, one: bool = True):
    """--design (one, or repeatable with every built-in by default), --t-final and --dt: for simulate and sweep."""
    if one:
        p.add_argument("--design", required=True, metavar="NAME_OR_FILE", help="built-in design name or design file")
        _load_timeout_arg(p)
    else:
        _design_arg(p)
    p.add_argument("--t-final", type=float, metavar="T", help="simulated time [s] (default: the design's)")
    p.add_argument("--dt", type=float, default=None, metavar="DT",
                   help=f"sample period {what} [s] (default {DEFAULT_DT:g}; an NMPC design: its own, 0.2 s)")


def _reality_args(p):
    """--tau-max and --body: shared by simulate and sweep."""
    p.add_argument("--tau-max", type=float, metavar="T",
                   help="clip every physical input to |tau| <= T, per axis, as an actuator would (the rigid body: "
                        "N m; default: the plant's bounds, none for the rigid body)")
    p.add_argument("--body", metavar="P1,P2,...", help="the true plant's parameters, while the controller keeps "
                                                      "--inertia (default: the same)")


def _delay_arg(p, note: str = ""):
    _int_arg(p, "--delay", 0, MAX_DELAY, default=0, metavar="K",
             help=f"the controller measures x K whole samples late ({note}default 0)")


def _method_arg(p):
    p.add_argument("--method", choices=("rk4", "euler"), default="rk4",
                   help="fixed-step method that advances xi over one sample in step (default rk4)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="rbsteer",
        description="Verify a control design's claims (the paper's rigid-body steering laws built in), lower "
                    "it to C, and check the C.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)  # subparsers are _Parser too: one-line errors

    v = sub.add_parser(
        "verify", help="check every claim of the designs (exit 0: requirements hold, 1: one fails, 2: bad input)",
        description="Decide every claim of the paper and of the designs. Exit 0 when every design's "
                    "V-dot identity holds, 1 when one fails, 2 for bad input.")
    _design_arg(v)
    v.add_argument("--json", action="store_true", help="print the claims as JSON")
    v.add_argument("--report", metavar="FILE.md", help="also write a Markdown report")
    v.set_defaults(run=_verify)

    g = sub.add_parser(
        "generate", help="regenerate the C controllers from the symbolic spec",
        description="Lower each design to C (CasADi code generation inside a Jinja2-rendered API). A design "
                    "is generated only if its V-dot requirement holds. Output is byte-identical run to run.")
    _design_arg(g)
    _method_arg(g)
    g.add_argument("--out", metavar="DIR",
                   help=f"output folder (default {DEFAULT_OUT}, for built-in designs only; a design file needs it)")
    g.add_argument("--check", action="store_true",
                   help="regenerate in a temporary folder; exit 1 listing the files that differ from DIR")
    g.add_argument("--force", action="store_true",
                   help="overwrite files in DIR that rbsteer did not write (symbolic links and folders are "
                        "still refused)")
    g.set_defaults(run=_generate)

    h = sub.add_parser(
        "harness", help="build and run the C harness against Python",
        description="Generate each design's C afresh, compile it with the system C compiler (warnings are "
                    "errors), and run mode 1 (vectors) and mode 2 (closed loop). Exit 1 on any failure. An NMPC "
                    "design runs harness/nmpc_harness.c, in the precisions it is validated in.")
    _design_arg(h)
    _method_arg(h)
    h.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the C build (repeatable; default double)")
    h.add_argument("--sanitize", action="store_true", help="build with -fsanitize=address,undefined")
    h.add_argument("--target", choices=__import__("codegen.targets").targets.CROSS_NAMES, default=None,
                   help="cross-compile the float build (an NMPC design: its double build) and run it on QEMU "
                        "(mps2-an386, microbit) with semihosting, against Python and the host float build")
    h.set_defaults(run=_harness)

    b = sub.add_parser(
        "build", help="the main job: verify, generate, build and run the harness for every built-in design",
        description="Verify every built-in design, generate its C into --out, build that folder with its "
                    "Makefile, and run the harness; print one summary. Exit 1 if any stage fails.")
    _method_arg(b)
    b.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    b.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the harness runs (repeatable; default double)")
    b.set_defaults(run=_build)

    s = sub.add_parser(
        "simulate", help="simulate the closed loop; plot and CSV",
        description="Simulate the closed loop: continuous (CVODES, abstol 1e-12, reltol 1e-10) or sampled "
                    "(the controller through the step Function exported to C every --dt, the plant by RK4 "
                    "between samples). Defaults: the design's x0 and xi0, its plant's parameters (the rigid "
                    "body: inertia diag(900, 800, 600) kg m^2), the design's gains and t-final (20 s; "
                    "smooth-steering 200 s).")
    _run_args(s, "in sampled mode")
    s.add_argument("--x0", metavar="X1,X2,...", help="initial state, one value per plant state (the rigid body: "
                                                 "angular velocity [rad/s])")
    s.add_argument("--xi0", metavar="...", help="initial controller state (comma-separated)")
    s.add_argument("--inertia", metavar="P1,P2,...", help="the plant's parameters in order, for body and controller "
                                                        "(the rigid body: principal inertia [kg m^2])")
    s.add_argument("--gains", metavar="k=v,...", help="gain values by name")
    s.add_argument("--mode", choices=("continuous", "sampled"), default=None,
                   help="default continuous; an NMPC design runs sampled only")
    _reality_args(s)
    s.add_argument("--noise", type=float, default=0.0, metavar="SIGMA",
                   help="Gaussian noise of std SIGMA on the measured x, seeded by --seed (--mode sampled; default 0)")
    _int_arg(s, "--seed", 0, default=0, metavar="S", help="seed of the --noise (default 0)")
    _delay_arg(s, "--mode sampled; ")
    _positive_arg(s, "--tol", default=1e-3, metavar="TOL",
                  help="report the time from which |x| < TOL to the end (default 1e-3)")
    s.add_argument("--plot", metavar="FILE.png|.svg|.pdf", help="write a plot of x, errors, V and torques")
    s.add_argument("--csv", metavar="FILE", help="write every signal, header row with units")
    s.set_defaults(run=_simulate)

    f = sub.add_parser("figures", help="write the paper's Figures 2-5 and the x3 and smooth-steering figures",
                       description="Reproduce the paper's Figures 2-5 and draw the x3 and smooth-steering "
                                   "figures (PNG), from continuous runs.")
    f.add_argument("--out", default="docs/figures", metavar="DIR", help="output folder (default docs/figures)")
    f.set_defaults(run=_figures)

    w = sub.add_parser(
        "sweep", help="Monte Carlo campaigns: closed-loop runs over x(0), body, noise, torque bound and delay",
        description="Sampled closed-loop runs (dt as in --dt), each drawn from --seed: x(0) uniform in a ball, "
                    "the true body (--body-spread), its noise seed; the campaign's --noise, --tau-max and --delay. "
                    "Reports the fraction that settles, quantiles of the settling time and final |x|, the fraction "
                    "with V never increasing, the peak torque, non-OK return codes, and the worst run with the "
                    "rbsteer simulate command that reproduces it. The generated C runs as Dask tasks, batches of "
                    "runs, on a LocalCluster of one worker a core started here (or --scheduler's workers); one "
                    "report a design, every built-in by default (a design a campaign cannot run is named, with "
                    "why, and skipped).")
    _run_args(w, "of the controller", one=False)
    _int_arg(w, "--samples", 1, default=100, metavar="N", help="number of runs (default 100)")
    w.add_argument("--radius", type=float, default=0.5, metavar="R",
                   help="ball radius, in the plant's state units (default 0.5)")
    _int_arg(w, "--seed", 0, default=0, metavar="S", help="random seed (default 0)")
    _positive_arg(w, "--tol", default=1e-3, metavar="TOL",
                  help="a run has settled when |x| < TOL from some sample to the end, in the state units "
                       "(default 1e-3)")
    _reality_args(w)
    w.add_argument("--body-spread", type=float, default=0.0, metavar="S",
                   help="each run's true body: each plant parameter x (1 + U(-S, S)), redrawn until the plant's "
                        "rules hold (the rigid body: triangle inequalities; default 0)")
    w.add_argument("--noise", type=float, default=0.0, metavar="SIGMA",
                   help="Gaussian noise of std SIGMA on the measured x, each run its own seed (default 0)")
    _delay_arg(w)
    w.add_argument("--backend", choices=("c", "casadi"), default="c",
                   help="c: the generated C controller and the plant's C, built once (default); casadi: the "
                        "reference, CasADi fold and map over threads, in this process")
    w.add_argument("--scheduler", metavar="WHERE",
                   help="where the C runs go: local (a Dask LocalCluster started and closed here; the default), "
                        "tcp://HOST:PORT (a running Dask scheduler, whose workers have rbsteer installed) or "
                        "threads (this process, no Dask)")
    _int_arg(w, "--workers", 1, default=None, metavar="N",
             help="worker processes of the LocalCluster (default: one a core)")
    w.add_argument("--out", metavar="FILE", help="write one JSON line per run (its inputs and results; one --design)")
    w.add_argument("--json", action="store_true",
                   help="print the report as JSON (no progress bar); for several designs, {\"reports\": [...], "
                        "\"skipped\": {name: why}}")
    w.set_defaults(run=_sweep)

    m = sub.add_parser(
        "mintime", help="the minimum time to steer the rigid body to rest under a torque bound",
        description="The minimum time to reach |x| <= R from x0 under |tau_i| <= T: CasADi Opti + IPOPT, free "
                    "final time, multiple shooting with one RK4 step per interval, several initial guesses; the "
                    "optimal input re-integrated by CVODES. Prints the time, the switching times of the "
                    "bang-bang input and the end-point error.")
    m.add_argument("--x0", metavar="a,b,c", help="initial angular velocity [rad/s] (default 0.5,0.5,0.5)")
    m.add_argument("--inertia", metavar="j1,j2,j3", help="principal inertia [kg m^2] (default 900,800,600)")
    m.add_argument("--tau-max", type=float, default=50.0, metavar="T", help="torque bound per axis [N m] (default 50)")
    m.add_argument("--radius", type=float, default=0.0, metavar="R",
                   help="target ball radius [rad/s] (default 0: the origin)")
    _int_arg(m, "--intervals", 2, default=200, metavar="N", help="input intervals and shooting nodes (default 200)")
    m.add_argument("--json", action="store_true", help='print {"t_min", "switches", "end_error"} as JSON')
    m.add_argument("--plot", metavar="FILE.png|.svg|.pdf", help="write a plot of x and tau")
    m.set_defaults(run=_mintime)

    r = sub.add_parser(
        "robustness", help="time to settle at the torque limit with a wrong body and measurement noise",
        description="For each design and torque bound, sampled closed loops from the design's x0 with the "
                    "torque clipped: the exact body, 10%% heavier, the eight per-axis +-10%% errors, noise "
                    "sigma 1e-3 rad/s; the time from which |x| < --tol to the end. An NMPC design gets the "
                    "bound as its own gain tau_max too. Default designs: nmpc-detumble, fast-steering, "
                    "smooth-steering. Prints a Markdown table.")
    _design_arg(r)
    r.add_argument("--tau-max", type=float, action="append", metavar="T",
                   help="torque bound [N m] (repeatable; default 50 and 500)")
    r.add_argument("--t-final", type=float, default=100.0, metavar="T", help="run length [s] (default 100)")
    r.add_argument("--dt", type=float, default=1e-3, metavar="DT",
                   help="sample period [s] of the closed-form designs (default 1e-3; an NMPC design runs at its "
                        "own, 0.2 s)")
    r.add_argument("--tol", type=float, default=1e-3, metavar="TOL", help="settling threshold (default 1e-3)")
    r.add_argument("--json", action="store_true", help="print every case as JSON")
    r.set_defaults(run=_robustness)

    n = sub.add_parser(
        "bench", help="benchmark the generated step against SymPy's C, hand-written C and CasADi's raw call",
        description="For each design and method (rk4, euler): ns/call (median of --runs runs of --calls "
                    "calls, -O2), instructions/call (valgrind callgrind, where valgrind exists), and code size "
                    "of (a) the generated API step, (b) the raw CasADi call, (c) SymPy's C with CSE, (d) the "
                    "hand-written reference; plus the toolchain's cold latency and the campaign throughput "
                    "(runs/s of rbsteer sweep's C on one core, on Dask, and of the CasADi reference). NMPC "
                    "designs: the closed-loop time against the minimum time computed in the same run, the C "
                    "step's median, p99 and worst time, and the Cortex-M4F image (docs/performance.md).")
    _design_arg(n)
    n.add_argument("--json", action="store_true", help="print the figures as JSON")
    _int_arg(n, "--calls", 1, default=1_000_000, metavar="N", help="calls per timing run (default 1e6)")
    _int_arg(n, "--runs", 1, MAX_BENCH_RUNS, default=5, metavar="R",
             help=f"timing runs, median reported (default 5, at most {MAX_BENCH_RUNS})")
    n.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    _int_arg(n, "--latency-runs", 0, default=3, metavar="N",
             help="cold runs of verify/generate/harness/build timed (default 3; 0 skips)")
    _int_arg(n, "--campaign-runs", 0, default=200, metavar="N",
             help="campaign throughput: N runs of 20 s at 1 ms a repeat, on smooth-steering and paper-adaptive "
                  "(those of them given with --design), C on one core, CasADi, and C on a Dask LocalCluster "
                  "(default 200; 0 skips)")
    _int_arg(n, "--campaign-repeats", 1, MAX_BENCH_RUNS, default=3, metavar="R",
             help="campaign repeats, median reported (default 3)")
    n.set_defaults(run=_bench)
    return p


def _options(parser) -> dict[str, bool]:
    """Option string -> whether it takes a value, for ``parser``'s own options."""
    # argparse has no public listing of a parser's actions; `_actions` has been stable since 3.2.
    return {s: a.nargs != 0 for a in parser._actions for s in a.option_strings}


def _attach_values(parser, argv: list[str]) -> list[str]:
    """``--opt VALUE`` as ``--opt=VALUE`` for every option that takes a value.

    argparse reads a VALUE that starts with ``-`` as an option (``--x0 -0.4,0.6,0.3``);
    getopt_long, and users, read it as the value. A VALUE that is itself one of the
    command's options is left alone, so ``--design --json`` still says --design lacks
    its value. Abbreviations follow argparse's: a unique prefix of a long option.
    """
    commands = next((a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction)), {})
    opts, out, i = _options(parser), [], 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            return out + argv[i:]
        if tok.startswith("--") and tok not in opts and "=" not in tok and parser.allow_abbrev:
            matches = [o for o in opts if o.startswith(tok)]
            tok = matches[0] if len(matches) == 1 else tok
        if opts.get(tok) and i + 1 < len(argv) and argv[i + 1] not in opts:
            out.append(f"{tok}={argv[i + 1]}" if tok.startswith("--") else tok + argv[i + 1])
            i += 2
            continue
        if tok in commands:
            opts, commands = _options(commands[tok]), {}
        out.append(argv[i])
        i += 1
    return out


def parse_args(argv) -> argparse.Namespace:
    """``argv`` parsed as users type it (see `_attach_values`); a usage error exits 2 with one line."""
    parser = build_parser()
    return parser.parse_args(_attach_values(parser, list(argv)))


def _run(args, sig) -> int:
    from design.errors import RbsteerError

    try:
        code = args.run(args)
    except RbsteerError as exc:
        if sig.signum:  # an interrupt that a library reported as its own failure
            raise KeyboardInterrupt from None
        return _fail(str(exc))
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        return _fail(f"{where}{exc.strerror or exc}")
    sys.stdout.flush()
    return code


def main(argv=None) -> int:
    """Run the command line; the exit status: 0, 1 (a check failed), 2 (bad input, one line),
    128 + N for signal N (130 for Ctrl-C, 143 for SIGTERM; one line), 141 for a closed stdout."""
    from rbsteer.exits import Signals, quiet_closed_stdout

    with Signals() as sig:
        try:
            try:
                args = parse_args(sys.argv[1:] if argv is None else argv)
            except SystemExit as exc:  # --help, --version (0) or a usage error (2), already printed
                return exc.code
            if "real" in vars(args) and args.real is None:
                args.real = ["double"]
            code = _run(args, sig)
            return sig.exit() if sig.signum else code
        except KeyboardInterrupt:
            return sig.exit()
        except BrokenPipeError:
            return quiet_closed_stdout()


if __name__ == "__main__":
    sys.exit(main())

"""The `rbsteer` command line: argparse only; each subcommand runs its module of `rbsteer.commands`."""

from __future__ import annotations

import argparse
import math
import os
import re
import sys

from codegen.targets import CROSS_NAMES
from rbsteer import __version__
from rbsteer.commands import DEFAULT_DT, DEFAULT_OUT
from rbsteer.world import WORLDS

#: design.library.PLANTS' names, without importing the designs here (a test holds them equal)
PLANT_NAMES = ("rigid-body", "rigid-body-attitude", "rigid-body-attitude-3")

__all__ = ["main", "build_parser", "parse_args"]

#: rbsteer.campaign.MAX_DELAY, here so that building the parser imports no CasADi (a test ties them)
MAX_DELAY = 1000
#: design.loader.DEFAULT_LOAD_TIMEOUT, here so that building the parser imports no SymPy (a test ties them)
LOAD_TIMEOUT = 30.0
#: bench.c keeps at most this many timing runs
MAX_BENCH_RUNS = 64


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
    """An ArgumentParser whose usage errors are one line, like every other rbsteer error (no usage block),
    and that keeps its own options (``value_options``: option string -> whether it takes a value) and
    subcommands (``commands``: name -> parser) for `_attach_values`."""

    def __init__(self, *args, **kw):
        self.value_options: dict[str, bool] = {}  # before argparse adds --help through add_argument
        self.commands: dict = {}
        super().__init__(*args, **kw)

    def add_argument(self, *names, **kw):
        action = super().add_argument(*names, **kw)
        self.value_options.update(dict.fromkeys(action.option_strings, action.nargs != 0))
        return action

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
    _positive_arg(p, "--load-timeout", default=LOAD_TIMEOUT, metavar="S",
                  help=f"seconds a design file may take to load (default {LOAD_TIMEOUT:g})")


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
    p.add_argument("--t-final", type=float, metavar="T",
                   help="simulated time [s] (default: the world's, else the design's)")
    p.add_argument("--dt", type=float, default=None, metavar="DT",
                   help=f"sample period {what} [s] (default: the world's gyro period, else {DEFAULT_DT:g}; an NMPC "
                        "design: its own, 0.2 s)")


def _reality_args(p):
    """--tau-max and --body: shared by simulate and sweep."""
    p.add_argument("--tau-max", type=float, metavar="T",
                   help="clip every physical input to |tau| <= T, per axis, as an actuator would (the rigid body: "
                        "N m; default: the world's, else the plant's bounds, none for the rigid body)")
    p.add_argument("--body", metavar="P1,P2,...", help="the true plant's parameters, while the controller keeps "
                                                      "--inertia (default: the same)")


def _delay_arg(p, note: str = ""):
    _int_arg(p, "--delay", 0, MAX_DELAY, default=None, metavar="K",
             help=f"the controller measures x K whole samples late (an NMPC design: its torque reaches the "
                  f"body K gyro samples of 1 ms into its sample; {note}default: the world's, 0 unless flight)")


def _world_arg(p):
    """--world: the named conditions (rbsteer.world); each option given alone still wins over it."""
    p.add_argument("--world", choices=tuple(WORLDS), default=None,
                   help="named conditions, each of whose options can still be given alone: "
                        + "; ".join(f"{w.name}: {w.summary}" for w in WORLDS.values()).replace("%", "%%")
                        + " (default ideal; docs/worlds.md)")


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
    p.commands = sub.choices  # name -> parser, filled by add_parser below

    v = sub.add_parser(
        "verify", help="check every claim of the designs (exit 0: requirements hold, 1: one fails, 2: bad input)",
        description="Decide every claim of the paper and of the designs. Exit 0 when every design's "
                    "V-dot identity holds, 1 when one fails, 2 for bad input.")
    _design_arg(v)
    v.add_argument("--json", action="store_true", help="print the claims as JSON")
    v.add_argument("--report", metavar="FILE.md", help="also write a Markdown report")
    v.add_argument("--no-cache", action="store_true",
                   help="decide every claim afresh (default: verdicts whose design, checks and library versions "
                        "did not change come from the cache in ~/.cache/rbsteer, or $XDG_CACHE_HOME)")
    v.set_defaults(run="verify")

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
    g.set_defaults(run="generate")

    h = sub.add_parser(
        "harness", help="build and run the C harness against Python",
        description="Generate each design's C afresh, compile it with the system C compiler (warnings are "
                    "errors), and run mode 1 (vectors) and mode 2 (closed loop). Exit 1 on any failure. An NMPC "
                    "design runs harness/nmpc_harness.c, in the precisions it is validated in.")
    _design_arg(h)
    _method_arg(h)
    h.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the C build (repeatable; default double; with --target: each design's own, "
                        "another refused)")
    h.add_argument("--sanitize", action="store_true", help="build with -fsanitize=address,undefined")
    h.add_argument("--target", choices=CROSS_NAMES, default=None,
                   help="cross-compile the float build (an NMPC design: its double build, M4F only) and run it on "
                        "QEMU (mps2-an386, microbit) with semihosting, against Python and the host float build; "
                        "a design that does not fit is skipped by name")
    h.set_defaults(run="harness")

    b = sub.add_parser(
        "build", help="the main job: verify, generate, build and run the harness for every built-in design",
        description="Verify every built-in design, generate its C into --out, build that folder with its "
                    "Makefile, and run the harness; print one summary. Exit 1 if any stage fails.")
    _method_arg(b)
    b.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    b.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the harness runs (repeatable; default double)")
    b.set_defaults(run="build")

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
    _world_arg(s)
    s.add_argument("--noise", type=float, default=None, metavar="SIGMA",
                   help="Gaussian noise of std SIGMA on the measured x, seeded by --seed (--mode sampled; default: "
                        "the world's, 0 unless flight)")
    _int_arg(s, "--seed", 0, default=0, metavar="S",
             help="seed of the --noise and, in a world with a body spread, of the true body (default 0)")
    _delay_arg(s, "--mode sampled; ")
    _positive_arg(s, "--tol", default=None, metavar="TOL",
                  help="report the time from which |x| < TOL to the end (default 1e-3)")
    s.add_argument("--plot", metavar="FILE.png|.svg|.pdf", help="write a plot of x, errors, V and torques")
    s.add_argument("--csv", metavar="FILE", help="write every signal, header row with units")
    s.set_defaults(run="simulate")

    f = sub.add_parser("figures", help="write the paper's Figures 2-5 and the x3 and smooth-steering figures",
                       description="Reproduce the paper's Figures 2-5 and draw the x3 and smooth-steering "
                                   "figures (PNG), from continuous runs.")
    f.add_argument("--out", default="docs/figures", metavar="DIR", help="output folder (default docs/figures)")
    f.set_defaults(run="figures")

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
    _positive_arg(w, "--tol", default=None, metavar="TOL",
                  help="a run has settled when |x| < TOL from some sample to the end, in the state units "
                       "(default 1e-3)")
    _reality_args(w)
    _world_arg(w)
    w.add_argument("--body-spread", type=float, default=None, metavar="S",
                   help="each run's true body: each plant parameter x (1 + U(-S, S)), redrawn until the plant's "
                        "rules hold (the rigid body: triangle inequalities; default: the world's, 0 unless flight)")
    w.add_argument("--noise", type=float, default=None, metavar="SIGMA",
                   help="Gaussian noise of std SIGMA on the measured x, each run its own seed (default: the "
                        "world's, 0 unless flight)")
    _delay_arg(w)
    _int_arg(w, "--reference", 0, default=0, metavar="N",
             help="also solve, for the first N runs, each one's minimum time to |x| <= TOL on its true body at the "
                  "torque bound (rbsteer mintime, as Dask tasks), and report settle time / minimum time (default 0)")
    w.add_argument("--backend", choices=("c", "casadi"), default="c",
                   help="c: the generated C controller and the plant's C, built once (default); casadi: the "
                        "reference, CasADi fold and map over threads, in this process")
    w.add_argument("--scheduler", metavar="WHERE",
                   help="where the C runs go: local (a Dask LocalCluster started and closed here; the default), "
                        "tcp://HOST:PORT (a running Dask scheduler, whose workers have rbsteer installed) or "
                        "threads (this process, no Dask)")
    _int_arg(w, "--workers", 1, default=None, metavar="N",
             help="worker processes of the LocalCluster (default: one a core)")
    w.add_argument("--real", choices=("double", "float"), default="double",
                   help="precision of the generated C a composition's campaign flies (default double); float needs "
                        "both its parts validated in float (ekf-nmpc-detumble-m4f, ekf-fast-steering); every other "
                        "campaign runs its C in double")
    w.add_argument("--out", metavar="FILE", help="write one JSON line per run (its inputs and results; one --design)")
    w.add_argument("--json", action="store_true",
                   help="print the report as JSON (no progress bar); for several designs, {\"reports\": [...], "
                        "\"skipped\": {name: why}}")
    w.set_defaults(run="sweep")

    m = sub.add_parser(
        "mintime", help="the minimum time to steer a plant to rest under a bound on its inputs (the rigid body by "
                        "default)",
        description="The minimum time to reach |x| <= R from x0 under |tau_i| <= T: CasADi Opti + IPOPT, free "
                    "final time, multiple shooting with one RK4 step per interval, several initial guesses; the "
                    "optimal input re-integrated by CVODES. Prints the time, the switching times of the "
                    "bang-bang input and the end-point error. The plant: the two-torque rigid body, a built-in "
                    "plant with --plant (rigid-body-attitude: a rest-to-rest slew, Betts' benchmark), or with "
                    "--design the plant of a built-in design or a design file.")
    m.add_argument("--design", metavar="NAME_OR_FILE",
                   help="the plant of this design (a built-in name or a design file), its parameters, x0 and "
                        "set point (an NMPC design's target state, else the origin)")
    m.add_argument("--plant", choices=PLANT_NAMES, default=None,
                   help="a built-in plant (default rigid-body; rigid-body-attitude and rigid-body-attitude-3: "
                        "the attitude from the target and the rates, two or three torques, Betts' body and "
                        "150-degree slew unless --inertia and --x0 say otherwise)")
    _load_timeout_arg(m)
    m.add_argument("--x0", metavar="a,b,c", help="initial state (default: the design's x0; the rigid body's "
                                                 "0.5,0.5,0.5 rad/s)")
    m.add_argument("--inertia", metavar="j1,j2,j3", help="principal inertia [kg m^2] (default 900,800,600; "
                                                         "the attitude 5621,4547,2364; not with --design)")
    m.add_argument("--tau-max", type=float, default=None, metavar="T",
                   help="bound on every input (default: the plant's Input.bound; the rigid body without one: "
                        "50 N m)")
    m.add_argument("--radius", type=float, default=0.0, metavar="R",
                   help="target ball radius [rad/s] (default 0: the origin)")
    _int_arg(m, "--intervals", 2, default=200, metavar="N", help="input intervals and shooting nodes (default 200)")
    m.add_argument("--json", action="store_true", help='print {"t_min", "switches", "end_error"} as JSON')
    m.add_argument("--plot", metavar="FILE.png|.svg|.pdf", help="write a plot of x and tau")
    m.set_defaults(run="mintime")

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
    r.set_defaults(run="robustness")

    z = sub.add_parser(
        "fuzz", help="libFuzzer on each design's C API, with the contract as the oracle",
        description="Build each design's C API with its kind's libFuzzer target (harness/fuzz_*.c; clang "
                    "-fsanitize=fuzzer,address,undefined) and fuzz it for --seconds: x, dt, the parameters and the "
                    "state from the fuzzer's bytes (NaN, infinities, huge values, denormals, any bits). The oracle: "
                    "the codes in their documented order, the state bit-identical and the outputs zero on error, "
                    "finite outputs (and |tau_i| <= tau_max where the header states it) on RBSTEER_OK, no heap use, "
                    "each input within --timeout. Prints per design the executions, exec/s, corpus size and any "
                    "violation with its reproducer. Exit 1 on a violation, 2 without clang's libFuzzer.")
    _design_arg(z)
    _int_arg(z, "--seconds", 1, default=60, metavar="N", help="seconds of fuzzing per design (default 60)")
    z.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the C build (repeatable; default double)")
    z.add_argument("--work", metavar="DIR",
                   help="keep each design's corpus and crashes in DIR/<design>-<real> (reused by the next run; "
                        "default: a temporary folder, kept only when a violation is found)")
    _int_arg(z, "--timeout", 1, default=10, metavar="S", help="seconds one input may take (default 10)")
    z.set_defaults(run="fuzz")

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
             help="runs of verify and build (cold: an empty cache; cached: again, nothing changed), generate "
                  "and harness timed, each a fresh process (default 3; 0 skips)")
    _int_arg(n, "--campaign-runs", 0, default=200, metavar="N",
             help="campaign throughput: N runs of 20 s at 1 ms a repeat, on smooth-steering and paper-adaptive "
                  "(those of them given with --design), C on one core, CasADi, and C on a Dask LocalCluster "
                  "(default 200; 0 skips)")
    _int_arg(n, "--campaign-repeats", 1, MAX_BENCH_RUNS, default=3, metavar="R",
             help="campaign repeats, median reported (default 3)")
    _int_arg(n, "--soak-episodes", 0, default=1000, metavar="N",
             help="NMPC soak: N episodes of 60 s in the flight world (gyro noise, a body within 10%%), with the "
                  "monitor and without, for each NMPC design on the rigid body's rates, the world's plant "
                  "(default 1000; 0 skips)")
    _int_arg(n, "--fuzz-seconds", 0, default=5, metavar="N",
             help="executions per second of each design's fuzz target (rbsteer fuzz), N seconds each (default 5; "
                  "0 skips)")
    _int_arg(n, "--flight-runs", 0, default=1000, metavar="N",
             help="the flight world: N runs of rbsteer sweep --world flight for each composition and today's "
                  "designs, against issue 18's targets (default 1000; 0 skips)")
    _int_arg(n, "--flight-references", 0, default=100, metavar="M",
             help="the first M of those runs get their own minimum time on their true body (default 100)")
    _int_arg(n, "--drift-steps", 0, default=10_000_000, metavar="N",
             help="an estimator's float build against its double build over N noisy gyro samples (issue 18: its "
                  "estimates within 1%% of the double build's after 1e7; default 10000000; 0 skips)")
    n.add_argument("--quick", action="store_true",
                   help="every section from fewer, shorter runs (at most --calls 20000 --runs 1 --latency-runs 1 "
                        "--campaign-runs 40 --campaign-repeats 1 --soak-episodes 50 --fuzz-seconds 2 "
                        "--flight-runs 20 --flight-references 4 --drift-steps 100000), marked quick in the text and "
                        "the JSON")
    n.set_defaults(run="bench")
    return p


def _attach_values(parser, argv: list[str]) -> list[str]:
    """``--opt VALUE`` as ``--opt=VALUE`` for every option that takes a value.

    argparse reads a VALUE that starts with ``-`` as an option (``--x0 -0.4,0.6,0.3``);
    getopt_long, and users, read it as the value. A VALUE that is itself one of the
    command's options is left alone, so ``--design --json`` still says --design lacks
    its value. Abbreviations follow argparse's: a unique prefix of a long option.
    """
    commands = parser.commands
    opts, out, i = parser.value_options, [], 0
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
            opts, commands = commands[tok].value_options, {}
        out.append(argv[i])
        i += 1
    return out


def parse_args(argv) -> argparse.Namespace:
    """``argv`` parsed as users type it (see `_attach_values`); a usage error exits 2 with one line."""
    parser = build_parser()
    return parser.parse_args(_attach_values(parser, list(argv)))


def _run(args, sig) -> int:
    """The command's ``run`` (`rbsteer.commands`) with the parsed options; a user error is one line, exit 2."""
    import importlib

    from design.errors import RbsteerError

    options = {k: v for k, v in vars(args).items() if k not in ("run", "command")}
    if "load_timeout" in options:
        options["on_stuck"] = _give_up
    try:
        code = importlib.import_module(f"rbsteer.commands.{args.run}").run(**options).code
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
            code = _run(args, sig)
            return sig.exit() if sig.signum else code
        except KeyboardInterrupt:
            return sig.exit()
        except BrokenPipeError:
            return quiet_closed_stdout()


if __name__ == "__main__":
    sys.exit(main())

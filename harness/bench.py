"""`rbsteer bench`: the step's cost four ways, side by side in one run, and the toolchain's latency.

For each design and method (rk4, euler), one C program (harness/bench.c) holds
(a) the generated API step, (b) the raw CasADi function beneath it, (c) SymPy's
C code generator with CSE on the same laws (generated here, never committed) and
(d) the hand-written reference (harness/reference.c, the built-in designs only;
absent from the report for any other design), all compiled -O2 in separate
translation units and called through one function pointer. Figures:

- ns/call: median of RUNS runs of CALLS calls, inputs cycling over 256 sets;
- instructions/call: valgrind callgrind, (Ir of 2N calls - Ir of N calls) / N;
- code bytes: .text reachable from the step function, from a program linked with
  --gc-sections that keeps only that function, minus an empty baseline;
- the arithmetic operations in the CasADi graph, a lower bound for any evaluation.
"""

from __future__ import annotations

import math
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import casadi as ca
import sympy as sp
from sympy.utilities.codegen import C99CodeGen

from codegen.generate import generate
from codegen.kinds.closed_form.context import API_FUNCTIONS
from codegen.lowering import lower, step
from codegen.toolchain import STD_FLAGS

from .build import HarnessBuildError, find_compiler, supports
from .stack import stack_usage

__all__ = ["IMPLS", "LATENCY", "LATENCY_TARGETS", "BenchRow", "BuiltBench", "sympy_c", "op_count", "bench_design",
           "build_bench", "time_bench", "latency", "format_report"]

IMPLS = {
    "a": "generated API step",
    "b": "raw CasADi call",
    "c": "SymPy codegen + CSE",
    "d": "hand-written reference",
}
_NON_ARITH = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}


@dataclass
class BenchRow:
    design: str
    method: str
    impl: str
    name: str
    ns_median: float
    ns_runs: list
    instructions: float | None
    text_bytes: int | None


@dataclass
class BenchResult:
    design: str
    method: str
    graph_ops: int
    check: str
    rows: list = field(default_factory=list)
    absent: dict = field(default_factory=dict)  # impl -> why it has no row
    stack: dict = field(default_factory=dict)  # API function -> worst-case stack bytes on the host (gcc)


def op_count(f: ca.Function) -> int:
    """Arithmetic operations in a CasADi SX Function's algorithm."""
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in _NON_ARITH)


def sympy_c(design, method: str, prefix: str, out: Path) -> str:
    """Write SymPy's C (CSE on) of the design's step into ``out``; returns the function name."""
    nx, nu = design.plant.nx, design.plant.nu
    nxi, n_p = len(design.xi_names), len(design.vector_names)
    X, P, DT = sp.MatrixSymbol("x", nx, 1), sp.MatrixSymbol("p", n_p, 1), sp.Symbol("dt")
    XI = sp.MatrixSymbol("xi", max(nxi, 1), 1)
    tau, xi_next = step(design, [X[i] for i in range(nx)], [XI[i] for i in range(nxi)],
                        [P[i] for i in range(n_p)], DT, method)
    TAU = sp.MatrixSymbol("tau", nu, 1)
    name = f"sympy_{prefix}_step"
    eqs = [sp.Eq(TAU, sp.Matrix(tau))]
    args = (X, P, TAU)
    if nxi:
        XN = sp.MatrixSymbol("xi_next", nxi, 1)
        eqs.append(sp.Eq(XN, sp.Matrix(xi_next)))
        args = (X, XI, P, DT, TAU, XN)
    gen = C99CodeGen(project="rbsteer bench", cse=True)
    routine = gen.routine(name, eqs, argument_sequence=args, global_vars=None)
    [(c_name, c_text), (h_name, h_text)] = gen.write([routine], f"sympy_{prefix}", header=False, empty=False)
    (out / c_name).write_text(c_text)
    (out / h_name).write_text(h_text)
    return name


def _cc(cc, args, what):
    run = subprocess.run([cc, *args], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise HarnessBuildError(f"bench: compiling {what} failed: {(run.stderr or run.stdout).strip()[:400]}")
    return run


def _text_bytes(cc, objs, entries, work: Path) -> dict:
    """.text reachable from each function of ``entries`` (a program that keeps only it), minus an empty program
    (linked once); {} without binutils' `size`."""
    if shutil.which("size") is None:
        return {}

    def size_of(main_src, name):
        src = work / f"{name}.c"
        src.write_text(main_src)
        exe = work / name
        _cc(cc, ["-O2", "-ffunction-sections", "-Wl,--gc-sections", str(src), *objs, "-o", str(exe), "-lm"],
            name)
        out = subprocess.run(["size", "-A", str(exe)], capture_output=True, text=True, check=True).stdout
        return int(re.search(r"^\.text\s+(\d+)", out, re.M).group(1))

    base = "int main(void) { void (*volatile f)(void) = 0; return f != 0; }\n"
    # The baseline links the objects too, so their unused sections are what --gc-sections drops.
    empty = size_of(base, "keep_nothing")
    keep = "extern void {0}(void);\nint main(void) {{ void (*volatile f)(void) = {0}; return f == 0; }}\n"
    return {entry: size_of(keep.format(entry), f"keep_{entry}") - empty for entry in entries}


def _has_reference(ref: str, hdir: Path) -> bool:
    """Does harness/reference.h declare the hand-written step ``ref``? (It covers the built-ins only.)"""
    return re.search(rf"\b{re.escape(ref)}\(", (hdir / "reference.h").read_text(encoding="utf-8")) is not None


def _ref_stand_in(design, sym: str) -> str:
    """REF_FN for a design reference.c does not cover: row (d) calls SymPy's C (row c), so bench.c
    builds and its check passes; the row is then left out of the results.

    SymPy's function has the reference's arguments when the design has a controller state,
    and only (x, p, tau) when it has none.
    """
    if design.xi_names:
        return f"-DREF_FN={sym}"
    return f"-DREF_FN(x,xi,p,dt,tau,xn)=({sym}(x,p,tau),(void)(xi),(void)(dt),(void)(xn))"


def _instructions(exe: Path, impl: str, calls: int) -> float | None:
    if shutil.which("valgrind") is None:
        return None

    def ir(n):
        run = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe), "count",
                              impl, str(n)], capture_output=True, text=True, check=False)
        m = re.search(r"Collected : (\d+)", run.stderr)
        if run.returncode != 0 or not m:
            raise HarnessBuildError(f"bench: callgrind failed on ({impl}): {run.stderr.strip()[-300:]}")
        return int(m.group(1))

    return (ir(2 * calls) - ir(calls)) / calls


def bench_design(design, method: str, work: Path, calls: int = 1_000_000, runs: int = 5,
                 callgrind: bool = True, callgrind_calls: int = 2000, cc: str | None = None) -> BenchResult:
    """`build_bench`, then `time_bench`: one design and method, all four rows."""
    return time_bench(build_bench(design, method, work, callgrind, callgrind_calls, cc), calls, runs)


@dataclass
class BuiltBench:
    """A bench program built, checked and measured in all but time (`build_bench`); `time_bench` times it."""

    result: BenchResult  # its rows without their times
    exe: Path


def build_bench(design, method: str, work: Path, callgrind: bool = True, callgrind_calls: int = 2000,
                cc: str | None = None) -> BuiltBench:
    """Build ``design``'s bench program in ``work``, check that its implementations agree, and measure what does
    not depend on the machine's load: instructions (callgrind), code bytes and stack. Independent of any
    other design's, so the designs' builds may run side by side; their times may not (`time_bench`)."""
    cc = cc or find_compiler()
    low = lower(design, method)
    prefix = low.prefix
    work.mkdir(parents=True, exist_ok=True)
    generate([design], work, method)
    sym = sympy_c(design, method, prefix, work)
    ref = f"ref_{prefix}_step_{method}"
    hdir = Path(str(resources.files("harness")))
    has_ref = _has_reference(ref, hdir)
    base = [*STD_FLAGS, "-O2", "-Wall", "-Wextra", f"-I{work}", f"-I{hdir}", "-ffunction-sections"]
    units = [(work / f"{prefix}.c", []), (work / f"{prefix}_casadi.c", []),
             (work / f"sympy_{prefix}.c", ["-Wno-unused-parameter"]), (hdir / "reference.c", [])]
    objs = []
    for src, extra in units:
        obj = work / (src.stem + ".o")
        _cc(cc, [*base, *extra, "-c", str(src), "-o", str(obj)], src.name)
        objs.append(str(obj))
    exe = work / "bench"
    defs = [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"',
            f'-DRBS_CASADI_HEADER="{prefix}_casadi.h"', f"-DSYMPY_FN={sym}",
            f"-DREF_FN={ref}" if has_ref else _ref_stand_in(design, sym)]
    _cc(cc, [*base, *defs, str(hdir / "bench.c"), *objs, "-o", str(exe), "-lm"], "bench.c")
    chk = subprocess.run([str(exe), "check"], capture_output=True, text=True, check=False)
    if chk.returncode != 0:
        raise HarnessBuildError(f"bench: the implementations of {design.name} ({method}) disagree:\n{chk.stdout}")
    # the generated functions' link names carry the precision (bench builds double)
    entries = {"a": f"{prefix}_step_double", "b": f"{prefix}_casadi_step_double", "c": sym, "d": ref}
    check_line = chk.stdout.splitlines()[0]
    result = BenchResult(design.name, method, op_count(low.step), check_line)
    result.stack = _host_stack(cc, base, work, prefix)
    if not has_ref:
        result.absent["d"] = f"harness/reference.c has no hand-written law for {design.name}"
        result.check = re.sub(r", \(d\) worst \S+", "", check_line)  # (d) ran (c) again
    kept = [impl for impl in IMPLS if impl not in result.absent]
    sizes = _text_bytes(cc, objs, [entries[impl] for impl in kept], work)
    for impl in kept:
        result.rows.append(BenchRow(
            design.name, method, impl, IMPLS[impl], math.nan, [],
            _instructions(exe, impl, callgrind_calls) if callgrind else None, sizes.get(entries[impl])))
    return BuiltBench(result, exe)


def time_bench(built: BuiltBench, calls: int = 1_000_000, runs: int = 5) -> BenchResult:
    """Time each row of ``built`` (median of ``runs`` runs of ``calls`` calls), alone on the machine: run one
    design's timing after another, never side by side."""
    timing = subprocess.run([str(built.exe), "time", str(calls), str(runs)], capture_output=True, text=True,
                            check=True)
    times = {}
    for line in timing.stdout.splitlines():
        parts = line.split()
        times[parts[1]] = ([float(v) for v in parts[2:-2]], float(parts[-1]))
    for row in built.result.rows:
        row.ns_runs, row.ns_median = times[row.impl]
    return built.result


def _host_stack(cc: str, base, work: Path, prefix: str) -> dict:
    """Worst-case stack of each API function (double, host), where the compiler has -fcallgraph-info (gcc)."""
    if not supports(cc, "-fcallgraph-info=su"):
        return {}
    names = [f"{prefix}_{fn}_double" for fn in API_FUNCTIONS]
    usage = stack_usage(cc, [*base, "-fno-function-sections"], [work / f"{prefix}.c", work / f"{prefix}_casadi.c"],
                        work / "stack", names)
    return {fn: u.bytes for fn, u in zip(API_FUNCTIONS, usage)}


#: latency()'s rows: name -> (command, whether it runs on the cache of the row before with nothing changed,
#: its rough share of a run's time, for the progress line's estimate)
LATENCY = {
    "verify cold": (["verify"], False, 3),
    "verify cached": (["verify"], True, 0.1),
    "generate": (["generate", "--out", "{out}/lat-generate"], False, 2),
    "harness": (["harness"], False, 6),
    "build cold": (["build", "--out", "{out}/lat-build"], False, 10),
    "build cached": (["build", "--out", "{out}/lat-build"], True, 0.3),
    "mintime": (["mintime", "--radius", "1e-3"], False, 0.5),  # the reference minimum time, 20.010 s
}
#: issue 21's targets on the 2-core machine, seconds
LATENCY_TARGETS = {"verify cold": 5.0, "verify cached": 1.0, "build cold": 25.0, "build cached": 4.0}


def latency(runs: int = 3, work: Path | None = None, on_step=None) -> dict:
    """Wall time of the toolchain's commands in a fresh process: name (`LATENCY`) -> (median, runs).

    Cold: an empty cache folder (``RBSTEER_CACHE_DIR``) and a fresh output folder; cached: the same
    command again on the cache and the folder the row before left, nothing changed. The rows are
    interleaved run by run, so the machine's load falls on all of them. ``on_step(label, weight)``
    is told as each run begins (its weight from `LATENCY`).
    """
    import os
    import tempfile

    out = Path(work) if work else Path(".")
    res = {k: [] for k in LATENCY}
    env = {k: v for k, v in os.environ.items() if k != "RBSTEER_CACHE"}  # the cache on, in folders of our own
    for i in range(runs):
        cache = None
        for k, (args, again, weight) in LATENCY.items():
            if not again:
                cache = tempfile.mkdtemp(prefix="rbsteer-bench-cache-", dir=out)
                shutil.rmtree(out / "lat-build", ignore_errors=True)
            if on_step:
                on_step(f"latency: rbsteer {k}, run {i + 1} of {runs}", weight)
            t0 = time.perf_counter()
            run = subprocess.run([sys.executable, "-m", "rbsteer.cli", *(a.format(out=out) for a in args)],
                                 capture_output=True, text=True, check=False, env={**env, "RBSTEER_CACHE_DIR": cache})
            res[k].append(time.perf_counter() - t0)
            if run.returncode != 0:
                raise HarnessBuildError(f"bench: rbsteer {k} failed: {run.stderr.strip()[-300:]}")
    return {k: (statistics.median(v), v) for k, v in res.items()}


def format_report(results: list[BenchResult], lat: dict | None) -> str:
    lines = []
    for r in results:
        lines.append(f"{r.design}, {r.method}: CasADi graph {r.graph_ops} arithmetic operations (lower bound); "
                     f"{r.check}")
        lines.append(f"  {'implementation':<28} {'ns/call':>9} {'instr/call':>11} {'.text B':>8} "
                     f"{'(a)/row ns':>11} {'(a)/row instr':>14}")
        a = r.rows[0]
        for row in r.rows:
            instr = f"{row.instructions:.0f}" if row.instructions is not None else "-"
            ri = (f"{a.instructions / row.instructions:.2f}" if row.instructions else "-")
            size = row.text_bytes if row.text_bytes is not None else "-"
            lines.append(f"  ({row.impl}) {row.name:<24} {row.ns_median:9.1f} {instr:>11} {size:>8} "
                         f"{a.ns_median / row.ns_median:11.2f} {ri:>14}")
        for impl, why in r.absent.items():
            lines.append(f"  ({impl}) {IMPLS[impl]:<24} absent: {why}")
        best = min((row.instructions for row in r.rows[2:] if row.instructions), default=None)
        b = r.rows[1]
        others = ", ".join(f"({row.impl})" for row in r.rows[2:])
        t1 = (f"(a) {a.instructions:.0f} vs best of {others} {best:.0f} instructions: "
              f"{'met' if a.instructions <= best else f'missed by {100 * (a.instructions / best - 1):.0f}%'}"
              if best and a.instructions else "(a) instructions: not measured (no valgrind)")
        t2 = (f"(a)/(b) time {a.ns_median / b.ns_median:.2f}: "
              f"{'met' if a.ns_median <= 1.1 * b.ns_median else 'missed'} (target 1.1)")
        lines.append(f"  targets: {t1}; {t2}")
        if r.stack:
            lines.append("  stack of the API, worst path (host, double, -O2; -fstack-usage -fcallgraph-info): "
                         + ", ".join(f"{fn} {n} B" for fn, n in r.stack.items()))
        lines.append("")
    if lat:
        lines.append("toolchain latency, a fresh process (median of runs; cold: an empty cache folder, cached: "
                     "the same command again, nothing changed):")
        for k, (med, runs) in lat.items():
            target = LATENCY_TARGETS.get(k)
            mark = f"  target {target:g} s: {'met' if med <= target else 'missed'}" if target else ""
            lines.append(f"  rbsteer {k:<14} {med:6.2f} s   runs {' '.join(f'{v:.2f}' for v in runs)}{mark}")
    return "\n".join(lines)


def as_json(results, lat) -> dict:
    return {"results": [{**{k: v for k, v in asdict(r).items() if k != "rows"},
                         "rows": [asdict(row) for row in r.rows]} for r in results],
            "latency": {k: {"median": m, "runs": runs} for k, (m, runs) in (lat or {}).items()}}

"""libFuzzer on a design's C API, with the contract as the oracle: build the kind's target, run it, read its result.

Each kind's part (`harness.kinds`, its ``fuzz``) names its target program (`fuzz_closed_form.c`,
`fuzz_nmpc.c`, sharing `fuzz.h`) and what the oracle needs of the design (its usual dt, the
parameter that bounds the torque if the header states one). Here the design's C is generated
afresh, compiled with the program by clang ``-fsanitize=fuzzer,address,undefined`` (the
generated files with the strict flags too), and run for a time or a number of inputs. A
violation of the contract, a sanitizer's report, an input that runs past ``timeout`` seconds
(libFuzzer's ``-timeout``: the bounded time) or heap use ends the run, and libFuzzer writes
the input that did it (the reproducer: run the target on that file to see it again).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

from codegen.generate import generate
from codegen.lowering import c_prefix
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
from design.errors import RbsteerError

from .build import HarnessBuildError, kept_object
from .fuzz_target import FuzzTarget

__all__ = ["FuzzTarget", "FuzzResult", "FUZZ_FLAGS", "TIMEOUT", "fuzz_refusal", "objects_folder", "fuzz_folder",
           "build_fuzzer", "build_fuzzers", "run_fuzzer", "fuzz_design", "bench_fuzz", "FuzzBench", "bench_section"]

#: Compile and link flags of every fuzz target: libFuzzer's coverage and main, and the sanitizers, no recovery.
FUZZ_FLAGS = ("-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")
#: The generated files' coverage without libFuzzer's comparison tracing: it hooks every integer comparison, and
#: in qrqp's loops made an NMPC's cold step 4x slower (0.9 s against 0.2 s, measured), for nothing it could
#: guide: the API's checks compare floats, which it does not trace. The fuzz program keeps it.
API_COVERAGE = ("-fno-sanitize-coverage=trace-cmp",)
#: Seconds one input may take (libFuzzer's -timeout): the longest step, an NMPC's cold one of up to
#: 30 QPs, takes about 0.2 s under the sanitizers, so this is the bounded time with room for a loaded machine.
TIMEOUT = 10
_PROBE = "int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n"


@dataclass
class FuzzResult:
    """One target's run: how much it ran, and the violation with its reproducer if it found one."""

    design: str
    real: str
    executions: int
    exec_per_s: float
    corpus: int            # inputs kept in the corpus folder
    seconds: float         # wall time of the run (not the build)
    violation: str | None  # the first line that says what broke, or None
    reproducer: Path | None
    output: str            # libFuzzer's output, for a report
    fuzzer: Path | None = None  # the target: ``fuzzer REPRODUCER`` runs that input again

    @property
    def ok(self) -> bool:
        return self.violation is None

    def line(self) -> str:
        head = (f"{self.design} ({self.real}): {self.executions} executions in {self.seconds:.1f} s, "
                f"{self.exec_per_s:.0f} exec/s, corpus {self.corpus}")
        if self.ok:
            return head + ", no violation"
        where = f"{self.reproducer} (again: {self.fuzzer} {self.reproducer})" if self.reproducer else "none written"
        return head + f"\nVIOLATION: {self.violation}\nreproducer: {where}"


def _clang() -> str | None:
    return shutil.which("clang")


@cache
def fuzz_refusal() -> str | None:
    """None when clang with libFuzzer and the sanitizers can build a target here, else what is missing, in one line."""
    cc = _clang()
    if cc is None:
        return "rbsteer fuzz needs clang, which is not on PATH (Debian: apt-get install clang libclang-rt-dev)"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text(_PROBE, encoding="utf-8")
        run = subprocess.run([cc, *FUZZ_FLAGS, str(src), "-o", str(Path(tmp) / "probe")], capture_output=True,
                             text=True, check=False)
    if run.returncode != 0:
        missing = re.search(r"cannot find (\S*libclang_rt\.\S+?)(?::|\s)", run.stderr)
        what = Path(missing.group(1)).name if missing else (run.stderr.strip().splitlines() or ["?"])[-1]
        return (f"clang cannot build a libFuzzer target (-fsanitize=fuzzer,address,undefined): {what} is missing "
                "(Debian: apt-get install libclang-rt-dev)")
    return None


def objects_folder(work: Path) -> Path:
    """Where fuzz objects are kept: ``fuzz-objects`` in rbsteer's cache folder (`design.cache_folder`), so
    that a later run on the same C reuses them, or ``work``/objects with ``RBSTEER_CACHE=off``."""
    from design.cache_folder import cache_dir, enabled

    return cache_dir() / "fuzz-objects" if enabled() else Path(work) / "objects"


def build_fuzzer(design, target: FuzzTarget, real: str, work: Path, objects: Path | None = None) -> Path:
    """Generate ``design``'s C into ``work``/c and build its kind's fuzz target there; returns the executable.

    Each object is kept in ``objects`` (default `objects_folder`) under the hash of what it is compiled
    from (its source, every header it may include, the flags with the folders named by placeholders, and
    clang's version), so a later build of the same C reuses it: an NMPC's CasADi file takes a minute
    under the sanitizers. No object holds the folder it was built in (its debug information names
    ``generated/`` and ``harness/``, ``-ffile-prefix-map``; each file is compiled by name in its folder), so
    an object is the same wherever it was built. A kept object the linker refuses is compiled again.
    """
    why = fuzz_refusal()
    if why:
        raise RbsteerError(why)
    work = Path(work)
    c_dir = work / "c"
    generate([design], c_dir)
    prefix = c_prefix(design)
    here = Path(str(resources.files("harness")))
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O1", f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{here}",
              f"-ffile-prefix-map={c_dir}=generated", f"-ffile-prefix-map={here}=harness", *FUZZ_FLAGS]
    api = [*STRICT_FLAGS, *API_COVERAGE]
    units = [(c_dir / f"{prefix}.c", api), (c_dir / f"{prefix}_casadi.c", api),
             (here / target.program, [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"',
                                      *target.defines()])]
    headers = b"".join(p.read_bytes() for p in sorted([*c_dir.glob("*.h"), *here.glob("*.h")]))
    objects = Path(objects) if objects else objects_folder(work)
    objects.mkdir(parents=True, exist_ok=True)
    cc = _clang()
    exe = work / "fuzzer"
    for attempt in (1, 2):
        built, reused = [], []
        for src, flags in units:
            # compiled from its own folder by name: UBSan's reports keep the file name as given (no prefix map
            # in clang 14), so an object holds no folder of the build
            obj, hit = kept_object([cc, *common, *flags, "-c", src.name], src, objects,
                                   {c_dir: "<generated>", here: "<harness>"}, headers, cwd=src.parent, run=_build)
            if hit:
                reused.append(obj)
            built.append(str(obj))
        try:
            _build([cc, *FUZZ_FLAGS, *built, "-o", str(exe), "-lm"], exe)
            return exe
        except HarnessBuildError:
            if attempt == 2 or not reused:
                raise
            for obj in reused:  # a kept object the linker refuses (damaged in the cache): never trusted, rebuilt
                obj.unlink(missing_ok=True)
    raise AssertionError("unreachable")


def build_fuzzers(jobs, objects: Path | None = None) -> list[Path]:
    """`build_fuzzer` for each ``(design, real, work)`` of ``jobs``, on the machine's cores (`design.parallel`,
    the largest C first); the executables in the order given."""
    from design.parallel import ordered_map

    from .kinds import fuzz_target

    jobs = list(jobs)
    return ordered_map([lambda d=d, r=r, w=w: build_fuzzer(d, fuzz_target(d), r, w, objects) for d, r, w in jobs],
                       costs=[_cost(d) for d, _, _ in jobs])


def _cost(design) -> float:
    """A fuzz build's rough cost: an NMPC design's CasADi file grows with its horizon, and builds ten to a
    hundred times as long as a closed-form law's."""
    return float(getattr(design, "horizon", 0) or 0) * 10 + 1


def _build(cmd, what: Path, cwd: Path | None = None) -> None:
    run = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=cwd)
    if run.returncode != 0:
        msg = (run.stderr or run.stdout).strip().splitlines()
        raise HarnessBuildError(f"compiling {what.name} for the fuzz target failed: " + " | ".join(msg[:6]))


_STAT = re.compile(r"^stat::(\w+):\s*(\d+)", re.M)
_UNIT = re.compile(r"Test unit written to (\S+)")
#: The first line that says what broke: the oracle's, a sanitizer's or libFuzzer's (a crash, a timeout).
_WHY = re.compile(r"^(rbsteer-fuzz: contract violation: .*|==\d+==\s*ERROR: .*|.*runtime error: .*|"
                  r"ALARM: working on the last Unit for .*)$", re.M)


def run_fuzzer(exe: Path, corpus: Path, crashes: Path, seconds: float | None = None, runs: int | None = None,
               timeout: int = TIMEOUT, design: str = "", real: str = "double") -> FuzzResult:
    """Run ``exe`` on ``corpus`` (kept and grown) for ``seconds`` or ``runs`` inputs; crashes go to ``crashes``."""
    corpus, crashes = Path(corpus), Path(crashes)
    corpus.mkdir(parents=True, exist_ok=True)
    crashes.mkdir(parents=True, exist_ok=True)
    cmd = [str(exe), f"-timeout={timeout}", "-print_final_stats=1", f"-artifact_prefix={crashes}/"]
    cmd += [f"-max_total_time={max(1, round(seconds))}"] if seconds is not None else []
    cmd += [f"-runs={runs}"] if runs is not None else []
    start = time.monotonic()
    run = subprocess.run([*cmd, str(corpus)], capture_output=True, text=True, check=False)
    elapsed = time.monotonic() - start
    text = run.stdout + run.stderr
    stats = {k: int(v) for k, v in _STAT.findall(text)}
    unit = _UNIT.search(text)
    why = _WHY.search(text)
    violation = None
    if run.returncode != 0 or unit:
        violation = why.group(1).strip() if why else f"the fuzzer exited {run.returncode}"
    return FuzzResult(design, real, stats.get("number_of_executed_units", 0),
                      float(stats.get("average_exec_per_sec", 0)), sum(1 for _ in corpus.iterdir()), elapsed,
                      violation, Path(unit.group(1)) if unit else None, text, Path(exe))


def fuzz_design(design, work: str | Path, real: str = "double", seconds: float | None = 60, runs: int | None = None,
                timeout: int = TIMEOUT, exe: Path | None = None) -> FuzzResult:
    """Build ``design``'s fuzz target in ``work``/<design>-<real> (unless ``exe``, built there by
    `build_fuzzers`, is given) and run it there, its corpus and crashes kept; the objects in
    `objects_folder`, for any later build of the same C."""
    from .kinds import fuzz_target

    base = fuzz_folder(work, design, real)
    exe = exe or build_fuzzer(design, fuzz_target(design), real, base, objects_folder(work))
    return run_fuzzer(exe, base / "corpus", base / "crashes", seconds, runs, timeout, design.name, real)


def fuzz_folder(work: str | Path, design, real: str) -> Path:
    """A design's folder in a fuzz run's ``work``: its C, target, corpus and crashes."""
    return Path(work) / f"{design.name}-{real}"


def bench_fuzz(designs, seconds: float, real: str = "double") -> list[dict]:
    """Executions per second of each design's fuzz target over ``seconds`` (a fresh corpus, a temporary folder).
    The targets are built first, on every core; then each runs alone, so that its figure is its own."""
    from .kinds import fuzz_target

    designs = list(designs)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        exes = build_fuzzers([(d, real, fuzz_folder(tmp, d, real)) for d in designs], objects_folder(tmp))
        for d, exe in zip(designs, exes):
            r = fuzz_design(d, tmp, real, seconds=seconds, exe=exe)
            rows.append({"design": d.name, "real": real, "program": fuzz_target(d).program,
                         "executions": r.executions, "exec_per_s": r.exec_per_s, "seconds": round(r.seconds, 2),
                         "corpus": r.corpus, "violation": r.violation})
    return rows


@dataclass
class FuzzBench:
    """`rbsteer bench`'s fuzz section: a row a design, or why there is none."""

    rows: list
    skipped: str | None = None

    @property
    def json(self) -> dict:
        return {"rows": self.rows, "skipped": self.skipped}

    @property
    def text(self) -> str:
        if self.skipped:
            return f"Fuzz targets: skipped: {self.skipped}"
        if not self.rows:
            return ""
        lines = ["Fuzz targets (rbsteer fuzz: libFuzzer with ASan and UBSan, the contract as the oracle, a fresh "
                 "corpus):", "| design | target | exec/s | executions | s | corpus | violation |",
                 "| --- | --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {r['design']} | {r['program']} | {r['exec_per_s']:.0f} | {r['executions']} | "
                  f"{r['seconds']:.1f} | {r['corpus']} | {r['violation'] or 'none'} |" for r in self.rows]
        return "\n".join(lines)


def bench_section(designs, seconds: float) -> FuzzBench:
    """The fuzz section over ``designs``, double builds, ``seconds`` each (0: skipped, no row)."""
    from .kinds import refusal

    if not seconds:
        return FuzzBench([])
    why = fuzz_refusal()
    if why:
        return FuzzBench([], why)
    return FuzzBench(bench_fuzz([d for d in designs if not refusal(d, "double", fuzz=True)], seconds))

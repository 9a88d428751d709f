"""`rbsteer build`, the main job: verify, generate, compile the folder, run the harness; one summary.

A stage whose inputs did not change since the last build into the same folder is skipped, and
the summary says so (`rbsteer.stages`: keys by content, like the verdicts'); the harness runs of
the designs are spread over the cores (`design.parallel`).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from codegen.generate import generate
from codegen.toolchain import STD_FLAGS, WARN_FLAGS
from design.claim import FAILS
from design.library import ALL, COMPOSITIONS, builtin
from design.paper.printed import STATEMENTS
from design.parallel import jobs, ordered_map
from design.verify import verify
from harness import kinds
from harness.build import find_compiler

from . import progress, stages

__all__ = ["build"]

SKIPPED = "unchanged, skipped"


def _cflags() -> str:
    return " ".join([*STD_FLAGS, "-O2", *WARN_FLAGS, "-Werror"])


def _compile_folder(out: Path, cc: str) -> tuple[bool, str]:
    """Run the generated Makefile with warnings as errors, in a scratch build folder, one file a core."""
    make = shutil.which("make")
    if make is None:
        return False, "make not found"
    build_dir = out / "build"
    run = subprocess.run([make, "-s", f"-j{jobs()}", "-C", str(out), f"CC={cc}", f"CFLAGS={_cflags()}",
                          f"BUILD={build_dir.name}"], capture_output=True, text=True, check=False)
    libs = sorted(p.name for p in build_dir.glob("*/*.a"))  # the Makefile writes $(BUILD)/$(REAL)/lib<prefix>.a
    shutil.rmtree(build_dir, ignore_errors=True)
    if run.returncode != 0:
        return False, (run.stderr or run.stdout).strip().splitlines()[0]
    return True, f"{len(libs)} static libraries, 0 warnings ({cc}, -Werror)"


def _stage(name: str, where, k: str, work, files=()):
    """``(summary, skipped)`` of a stage: its record's when its key ``k`` holds, else ``work()``'s
    ``(ok, summary, files)``, kept when ok."""
    record = stages.recall(name, where, k)
    if record is not None:
        return record["summary"], True, True
    ok, summary, files = work()
    if ok:
        stages.remember(name, where, k, summary, files)
    return summary, False, ok


def _harness(design, real: str, method: str, generated: Path):
    res = kinds.run(design, real, method, generated=generated)
    return res.ok, ", ".join(f"{m.mode} {m.passed} passed {m.failed} failed" for m in res.modes)


def build(out: str | Path = "generated_c", method: str = "rk4", reals=("double",), emit=print, designs=None) -> int:
    """Every stage for ``designs`` (default: every built-in); emits the summary and returns the exit status."""
    designs = [builtin(n) for n in ALL] if designs is None else list(designs)
    with progress.steps(3 + len(designs) * len(reals), "build"):
        return _build(Path(out), method, reals, emit, designs)


def _build(out: Path, method: str, reals, emit, designs) -> int:
    ok = True
    emit("rbsteer build")
    counts: dict = {}
    progress.step(f"verify: the claims of {len(designs)} designs")
    claims = verify(designs, counts=counts)
    paper_ids = set(STATEMENTS)
    false_paper = [c.id for c in claims if c.id in paper_ids and c.verdict == FAILS]
    reqs = [c for c in claims if c.requirement]
    held = [c for c in reqs if c.verdict != FAILS]
    ok &= len(held) == len(reqs)
    cached = f" ({SKIPPED}: verdicts from the cache)" if counts.get("cached") and not counts.get("decided") else ""
    emit(f"  verify:   {len(claims)} claims; requirements held {len(held)}/{len(reqs)}; "
         f"paper claims found false ({len(false_paper)}): {', '.join(false_paper)}{cached}")

    names = {d.name for d in designs}
    composed = [c for c in (make() for make in COMPOSITIONS.values()) if all(q.name in names for q in c.parts)]

    def gen():
        files = generate(designs + composed, out, method)
        return True, (f"{len(files)} files in {out} ({len(designs)} designs, {len(composed)} compositions, "
                      f"xi by {method})"), files

    progress.step("generate: the C")
    note, skipped, _ = _stage("generate", out, stages.key("generate", designs, method), gen)
    emit(f"  generate: {SKIPPED} ({note})" if skipped else f"  generate: {note}")
    cc = find_compiler()

    def comp():
        compiled, note = _compile_folder(out, cc)
        return compiled, f"{out}/Makefile: {note}", ()

    k = stages.key("compile", (), stages.folder_digest(out), stages.compiler_id(cc), shutil.which("make"), _cflags())
    progress.step("compile: the Makefile")
    note, skipped, compiled = _stage("compile", out, k, comp)
    ok &= compiled
    emit(f"  compile:  {SKIPPED} ({note})" if skipped else f"  compile:  {note}")
    runs = [(d, real) for d in designs for real in reals]
    whys = [kinds.refusal(d, real) for d, real in runs]
    keys = [stages.key("harness", [d], real, method, stages.compiler_id(cc)) for d, real in runs]
    names = [f"harness {d.name} {real}" for d, real in runs]  # one record each
    records = [None if why else stages.recall(name, out, k) for why, name, k in zip(whys, names, keys)]
    todo = [i for i, (why, rec) in enumerate(zip(whys, records)) if not why and rec is None]
    progress.step(f"harness: {len(todo)} runs", weight=max(len(runs), 1))
    # each reads the C the generate stage wrote (or found unchanged): what a fresh generation writes
    done = dict(zip(todo, ordered_map([lambda d=runs[i][0], r=runs[i][1]: _harness(d, r, method, out) for i in todo],
                                      # the costliest first: a design's claims' cost is a fair guess of its harness's
                                      # (the NMPC designs' big C and Python closed loops, the estimator's runs)
                                      costs=[getattr(runs[i][0], "decide_cost", 1.0) for i in todo])))
    for i, ((d, real), why) in enumerate(zip(runs, whys)):
        if why:
            emit(f"  harness:  {d.name} ({real}): not built: {why}")
        elif records[i] is not None:
            emit(f"  harness:  {d.name} ({real}): {SKIPPED} ({records[i]['summary']})")
        else:
            passed, note = done[i]
            ok &= passed
            if passed:
                stages.remember(names[i], out, keys[i], note)
            emit(f"  harness:  {d.name} ({real}): {note}")
    emit(f"  result:   {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1

"""`rbsteer build`, the main job: verify, generate, compile the folder, run the harness; one summary."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from codegen.generate import generate
from codegen.toolchain import STD_FLAGS, WARN_FLAGS
from design.claim import FAILS
from design.library import ALL, builtin
from design.paper.printed import STATEMENTS
from design.verify import verify
from harness import kinds
from harness.build import find_compiler

__all__ = ["build"]


def _compile_folder(out: Path, cc: str) -> tuple[bool, str]:
    """Run the generated Makefile with warnings as errors, in a scratch build folder."""
    make = shutil.which("make")
    if make is None:
        return False, "make not found"
    build_dir = out / "build"
    cflags = " ".join([*STD_FLAGS, "-O2", *WARN_FLAGS, "-Werror"])
    run = subprocess.run([make, "-s", "-C", str(out), f"CC={cc}", f"CFLAGS={cflags}", f"BUILD={build_dir.name}"],
                         capture_output=True, text=True, check=False)
    libs = sorted(p.name for p in build_dir.glob("*/*.a"))  # the Makefile writes $(BUILD)/$(REAL)/lib<prefix>.a
    shutil.rmtree(build_dir, ignore_errors=True)
    if run.returncode != 0:
        return False, (run.stderr or run.stdout).strip().splitlines()[0]
    return True, f"{len(libs)} static libraries, 0 warnings ({cc}, -Werror)"


def build(out: str | Path = "generated_c", method: str = "rk4", reals=("double",), emit=print) -> int:
    """Every stage for every built-in design; emits the summary and returns the exit status."""
    out = Path(out)
    designs = [builtin(n) for n in ALL]
    ok = True
    emit("rbsteer build")
    claims = verify(designs)
    paper_ids = set(STATEMENTS)
    false_paper = [c.id for c in claims if c.id in paper_ids and c.verdict == FAILS]
    reqs = [c for c in claims if c.requirement]
    held = [c for c in reqs if c.verdict != FAILS]
    ok &= len(held) == len(reqs)
    emit(f"  verify:   {len(claims)} claims; requirements held {len(held)}/{len(reqs)}; "
          f"paper claims found false ({len(false_paper)}): {', '.join(false_paper)}")
    files = generate(designs, out, method)
    emit(f"  generate: {len(files)} files in {out} ({len(designs)} designs, xi by {method})")
    cc = find_compiler()
    compiled, note = _compile_folder(out, cc)
    ok &= compiled
    emit(f"  compile:  {out}/Makefile: {note}")
    for d in designs:
        for real in reals:
            why = kinds.refusal(d, real)
            if why:
                emit(f"  harness:  {d.name} ({real}): not built: {why}")
                continue
            res = kinds.run(d, real, method)
            ok &= res.ok
            modes = ", ".join(f"{m.mode} {m.passed} passed {m.failed} failed" for m in res.modes)
            emit(f"  harness:  {d.name} ({real}): {modes}")
    emit(f"  result:   {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1

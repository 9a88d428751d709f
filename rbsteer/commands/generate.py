"""`rbsteer generate`: lower each design to C in a folder, or check that folder against a fresh regeneration."""

from __future__ import annotations

from design.errors import RbsteerError

from . import DEFAULT_OUT, Report, load, say

__all__ = ["run"]


def run(design=(), method="rk4", out=None, check=False, force=False, load_timeout=None, on_stuck=None,
        emit=say) -> Report:
    from codegen.generate import check as check_folder
    from codegen.generate import generate, with_parts
    from design.library import ALL, COMPOSITIONS

    designs = load(design, load_timeout, on_stuck)
    if not design:  # every built-in, and the compositions of them (their glue: the call sequence, the map)
        designs += [COMPOSITIONS[n]() for n in COMPOSITIONS]
    if out is None:
        user = [d.name for d in designs if d.name not in ALL and d.name not in COMPOSITIONS]
        if user:
            raise RbsteerError(f"design {user[0]} is from a file: pass --out DIR ({DEFAULT_OUT}/ holds the committed "
                               "C of the built-in designs only)")
        out = DEFAULT_OUT
    if check:
        res = check_folder(designs, out, method)
        for label, names in (("differs", res.differ), ("missing", res.missing), ("stale", res.stale)):
            for name in names:
                emit(f"{label}: {out}/{name}")
        emit(f"generate --check: {'up to date' if res.ok else 'out of date'} ({out})")
        return Report(0 if res.ok else 1, {"check": res})
    files = generate(designs, out, method, force=force)
    from codegen.context import design_ledger
    from design.report import verdict_line

    for d in with_parts(designs):
        if getattr(d, "parts", ()):
            emit(f"{d.name}: the composition of {' and '.join(q.name for q in d.parts)} (their verdicts above)")
        else:
            emit(verdict_line(d.name, design_ledger(d)))
    emit(f"wrote {len(files)} files to {out}")
    return Report(0, {"files": files})

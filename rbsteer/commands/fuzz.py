"""`rbsteer fuzz`: each design's C API under libFuzzer for a while, with the contract as the oracle."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run", "DEFAULT_SECONDS"]

#: --seconds' default: a long run of each design's target
DEFAULT_SECONDS = 60


def run(design=(), seconds=DEFAULT_SECONDS, real=None, work=None, timeout=None, load_timeout=None, on_stuck=None,
        emit=say) -> Report:
    """Fuzz every design (each built-in by default) in each of ``real`` (default double) for ``seconds``.

    The corpus and crashes of each go to ``work``/<design>-<real>: a temporary folder when ``work`` is
    None, removed after a clean run and kept, its path printed, when a target found a violation. Every
    target is built before any runs, on the machine's cores (its objects kept in rbsteer's cache folder
    for the next run: `harness.fuzz.objects_folder`); then each runs alone for ``seconds``.
    """
    import shutil
    import tempfile
    from pathlib import Path

    from design.errors import RbsteerError
    from harness import kinds
    from harness.fuzz import TIMEOUT, build_fuzzers, fuzz_design, fuzz_folder, fuzz_refusal, objects_folder

    why = fuzz_refusal()
    if why:
        raise RbsteerError(why)
    designs = load(design, load_timeout, on_stuck)
    base = Path(work) if work else Path(tempfile.mkdtemp(prefix="rbsteer-fuzz-"))
    plan, skipped = [], {}  # (design, real, why it is skipped or None), in the order printed
    for d in designs:
        for r in real or ("double",):
            refused = kinds.refusal(d, r, fuzz=True)
            if refused and design:
                raise RbsteerError(refused)
            plan.append((d, r, refused))
    # every target built first, on the machine's cores; then each runs alone
    exes = iter(build_fuzzers([(d, r, fuzz_folder(base, d, r)) for d, r, why in plan if not why],
                              objects_folder(base)))
    results = []
    for d, r, refused in plan:
        if refused:
            emit(f"{d.name} ({r}): skipped: {refused}")
            skipped[f"{d.name} ({r})"] = refused
            continue
        res = fuzz_design(d, base, r, seconds=seconds, timeout=timeout or TIMEOUT, exe=next(exes))
        emit(res.line())
        results.append(res)
    bad = [res for res in results if not res.ok]
    if bad:
        emit(f"{len(bad)} of {len(results)} targets broke the contract; corpus and reproducers in {base}")
    elif not work:
        shutil.rmtree(base, ignore_errors=True)
    return Report(1 if bad else 0, {"results": results, "skipped": skipped, "work": str(base)})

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
    None, removed after a clean run and kept, its path printed, when a target found a violation.
    """
    import shutil
    import tempfile
    from pathlib import Path

    from design.errors import RbsteerError
    from harness import kinds
    from harness.fuzz import TIMEOUT, fuzz_design, fuzz_refusal

    why = fuzz_refusal()
    if why:
        raise RbsteerError(why)
    designs = load(design, load_timeout, on_stuck)
    base = Path(work) if work else Path(tempfile.mkdtemp(prefix="rbsteer-fuzz-"))
    results, skipped = [], {}
    for d in designs:
        for r in real or ("double",):
            refused = kinds.refusal(d, r, fuzz=True)
            if refused and design:
                raise RbsteerError(refused)
            if refused:
                emit(f"{d.name} ({r}): skipped: {refused}")
                skipped[f"{d.name} ({r})"] = refused
                continue
            res = fuzz_design(d, base, r, seconds=seconds, timeout=timeout or TIMEOUT)
            emit(res.line())
            results.append(res)
    bad = [res for res in results if not res.ok]
    if bad:
        emit(f"{len(bad)} of {len(results)} targets broke the contract; corpus and reproducers in {base}")
    elif not work:
        shutil.rmtree(base, ignore_errors=True)
    return Report(1 if bad else 0, {"results": results, "skipped": skipped, "work": str(base)})

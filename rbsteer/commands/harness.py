"""`rbsteer harness`: build each design's C and check it against Python, on the host or on a target."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run"]


def run(design=(), method="rk4", real=None, sanitize=False, target=None, load_timeout=None,
        on_stuck=None, emit=say) -> Report:
    """``real``: the precisions (default double; on a target, each design's own, `harness.kinds`)."""
    from harness import kinds

    designs = load(design, load_timeout, on_stuck)
    if target:
        return _on_target(designs, bool(design), target, method, real or [None], emit)
    failed = False
    results = []
    for d in designs:
        for r in real or ("double",):
            why = kinds.refusal(d, r)
            if why:
                emit(f"== {d.name} ({r}) ==\nnot built: {why}")
                continue
            res = kinds.run(d, r, method, sanitize)
            emit(f"== {d.name} ({r}) ==")
            for m in res.modes:
                emit(m.output)
            results.append(res)
            failed |= not res.ok
    return Report(1 if failed else 0, {"results": results})


def _on_target(designs, named: bool, target: str, method: str, reals, emit) -> Report:
    """Each design on ``target`` in each of ``reals`` (None: its own); one that does not fit it is an error
    when named, else skipped by name."""
    from design.errors import RbsteerError
    from harness import kinds

    passed = failed = 0
    results, skipped = [], {}
    for d, r in ((d, r) for d in designs for r in reals):
        why = kinds.refusal(d, r, target)
        if why and named:
            raise RbsteerError(why)
        if why:
            emit(f"== {d.name} ==\nskipped on {target}: {why}")
            skipped[d.name] = why
            continue
        res = kinds.run_on_target(d, target, method)
        emit(f"== {d.name} ({res.real}) ==")
        for m in res.modes:
            emit(m.output)
        results.append(res)
        passed, failed = passed + res.passed, failed + res.failed + (not res.ok and not res.failed)
    if not results:
        raise RbsteerError(f"no design runs on --target {target} as asked: "
                           + "; ".join(f"{n}: {w}" for n, w in skipped.items()))
    emit(f"{passed} passed, {failed} failed")
    return Report(1 if failed else 0, {"results": results, "skipped": skipped})

"""`rbsteer harness`: build each design's C and check it against Python, on the host or on a target."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run"]


def run(design=(), method="rk4", real=None, sanitize=False, target=None, load_timeout=None,
        on_stuck=None, emit=say) -> Report:
    """``real``: the precisions (default double; on a target, each design's own, `harness.kinds`)."""
    from rbsteer import progress

    designs = load(design, load_timeout, on_stuck)
    runs = [(d, r) for d in designs for r in (real or [None] if target else real or ("double",))]
    steps = len(runs)
    if target:  # a run without --real builds each precision the design's on-target harness builds
        from harness import kinds

        steps = sum(1 if r else len(kinds.target_reals(d)) for d, r in runs)
    with progress.steps(steps, f"harness{f' --target {target}' if target else ''}"):
        if target:
            return _on_target(runs, bool(design), target, method, emit)
        return _on_host(runs, method, sanitize, emit)


def _attempt(d, r, method: str, sanitize: bool):
    """(the harness result, None) or (None, the exception it raised): what a worker sends back."""
    import traceback

    from design.errors import RbsteerError
    from harness import kinds

    try:
        return kinds.run(d, r, method, sanitize), None
    except Exception as exc:  # raised in the order of the designs, where a run one by one would raise it
        if not isinstance(exc, RbsteerError):  # a defect: where it happened, should it cross from a worker
            exc.add_note("raised in the harness run of " + d.name + ":\n" + traceback.format_exc())
        return None, exc


def _on_host(runs, method: str, sanitize: bool, emit) -> Report:
    """Each run built and checked, on every core (`design.parallel`: the costliest designs first, by their kind's
    ``decide_cost``); printed, and an error raised, in the order of ``runs``, as one by one."""
    from design.parallel import ordered_map
    from harness import kinds
    from rbsteer import progress

    whys = [kinds.refusal(d, r) for d, r in runs]
    todo = [i for i, why in enumerate(whys) if not why]
    if todo:
        progress.step(f"{len(todo)} run{'s' if len(todo) > 1 else ''}: compiling and checking",
                      weight=len(todo))
    done = dict(zip(todo, ordered_map([lambda d=runs[i][0], r=runs[i][1]: _attempt(d, r, method, sanitize)
                                       for i in todo], costs=[getattr(runs[i][0], "decide_cost", 1.0) for i in todo])))
    failed = False
    results = []
    for i, ((d, r), why) in enumerate(zip(runs, whys)):
        if why:
            emit(f"== {d.name} ({r}) ==\nnot built: {why}")
            continue
        res, exc = done[i]
        if exc is not None:
            raise exc
        emit(f"== {d.name} ({r}) ==")
        for m in res.modes:
            emit(m.output)
        results.append(res)
        failed |= not res.ok
    return Report(1 if failed else 0, {"results": results})


def _on_target(runs, named: bool, target: str, method: str, emit) -> Report:
    """Each (design, precision) of ``runs`` on ``target`` (precision None: its own); one that does not fit it
    is an error when named, else skipped by name."""
    from design.errors import RbsteerError
    from harness import kinds
    from rbsteer import progress

    passed = failed = 0
    results, skipped = [], {}
    for d, r in runs:
        why = kinds.refusal(d, r, target)
        if why and named:
            raise RbsteerError(why)
        if why:
            emit(f"== {d.name} ==\nskipped on {target}: {why}")
            skipped[d.name] = why
            continue
        for real in [r] if r else kinds.target_reals(d):  # no --real: each precision its harness builds
            progress.step(f"{d.name}: cross-compiling and running on QEMU ({real})")
            res = kinds.run_on_target(d, target, method, real)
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

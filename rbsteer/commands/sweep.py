"""`rbsteer sweep`: Monte Carlo campaigns of sampled closed loops, one report a design, run in C on Dask."""

from __future__ import annotations

from design.errors import RbsteerError

from . import DEFAULT_DT, Report, load, say

__all__ = ["run"]


def run(design=(), t_final=None, dt=None, samples=100, radius=0.5, seed=0, tol=None, tau_max=None, body=None,
        body_spread=None, noise=None, delay=None, world=None, reference=0, backend="c", scheduler=None, workers=None,
        out=None, json=False, load_timeout=None, on_stuck=None, real="double", emit=say) -> Report:
    """The options as the command line names them; None: the ``world``'s value (`rbsteer.world`). A world
    other than ideal also runs each design's campaign from its own x(0) (the same bodies and noise)."""
    import json as _json

    from design.library import ALL
    from rbsteer.campaign import format_report
    from rbsteer.campaigns import run_campaigns, supports
    from rbsteer.simulate import parse_vector
    from rbsteer.world import resolve

    w = resolve(world, t_final=t_final, tau_max=tau_max, noise=noise, tol=tol, delay=delay, body_spread=body_spread)

    if out and len(design) != 1:
        raise RbsteerError("--out writes one design's runs: give one --design with it")
    names = list(design) or list(ALL)  # a design a campaign cannot run is skipped, named, by the campaign
    designs = load(design, load_timeout, on_stuck)
    scheduler = scheduler or ("local" if backend == "c" else "threads")
    if workers and scheduler != "local":
        raise RbsteerError("--workers sizes the LocalCluster started here (--scheduler local)")
    bodies = [parse_vector(body, len(d.plant.params), "--body") if supports(d) is None else None for d in designs]
    precision = {}
    if real != "double":  # the composed runner builds either precision; the other campaigns' C is double
        from design.composition import Composition

        other = [n for n, d in zip(names, designs) if not isinstance(d, Composition)]
        if other:
            raise RbsteerError(f"--real {real} flies a composition's C in {real}; {', '.join(other)} "
                               f"{'is not a composition' if len(other) == 1 else 'are not compositions'} (their "
                               "campaigns run in double): give --design with compositions only")
        for d in designs:  # before any campaign runs
            if d.precision_refusal(real):
                raise RbsteerError(f"--real {real}: {d.precision_refusal(real)}")
        precision = {"real": real}
    reports, skipped = run_campaigns(
        designs, names, bodies, scheduler=scheduler, workers=workers, samples=samples, radius=radius, seed=seed,
        t_final=w["t_final"], dt=dt, gyro_dt=DEFAULT_DT if w["gyro_dt"] is None else w["gyro_dt"], tol=w["tol"],
        tau_max=w["tau_max"], body_spread=w["body_spread"], noise=w["noise"], delay=w["delay"], backend=backend,
        fixed_start=world not in (None, "ideal"), reference=reference, progress=not json, out=out,
        on_report=None if json else lambda r: emit(format_report(r) + "\n"), **precision)
    if json:
        one = len(design) == 1 and not skipped
        emit(_json.dumps(reports[0].as_dict() if one else {"reports": [r.as_dict() for r in reports],
                                                          "skipped": skipped}, indent=2))
    else:
        for name, why in skipped.items():
            emit(f"skipped {name}: {why}")
    return Report(0, {"reports": reports, "skipped": skipped})

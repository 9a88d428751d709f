"""`rbsteer mintime`: the minimum time to steer the rigid body to rest under a torque bound."""

from __future__ import annotations

from . import Report, say

__all__ = ["run"]


def run(x0=None, inertia=None, tau_max=50.0, radius=0.0, intervals=200, json=False, plot=None,
        emit=say) -> Report:
    import json as _json

    from design.rigid_body import rigid_body
    from rbsteer.mintime import min_time
    from rbsteer.simulate import parse_vector

    plant = rigid_body(parse_vector(inertia, 3, "--inertia"))
    x0 = parse_vector(x0, plant.nx, "--x0") or plant.x0
    res = min_time(plant, x0, tau_max, radius=radius, intervals=intervals)
    if plot:
        from rbsteer.plots import plot_mintime

        plot_mintime(res, plant, plot)
    if json:
        emit(_json.dumps(res.as_dict(), indent=2))
        return Report(0, {"result": res})
    target = f"|x| <= {radius:g} rad/s" if radius > 0 else "the origin"
    emit(f"minimum time to {target} from x0 = {tuple(x0)} at |tau| <= {tau_max:g} N m: {res.t_min:.6f} s "
         f"({intervals} intervals, {res.converged} of {res.guesses} initial guesses converged)")
    for name, times in res.switches_by_input.items():
        emit(f"  {name} switches at: {', '.join(f'{t:.4f}' for t in times) or 'never'} s")
    emit(f"  end-point error (CVODES on the optimal input): {res.end_error:.3g} rad/s")
    return Report(0, {"result": res})

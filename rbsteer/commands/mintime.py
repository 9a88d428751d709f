"""`rbsteer mintime`: the minimum time to steer a plant to rest under a bound on its inputs (the rigid body by
default; any design's plant with ``--design``)."""

from __future__ import annotations

from . import Report, say

__all__ = ["run"]


def run(x0=None, inertia=None, tau_max=None, radius=0.0, intervals=200, json=False, plot=None, design=None,
        plant=None, load_timeout=None, on_stuck=None, emit=say) -> Report:
    import json as _json

    from design.errors import RbsteerError
    from design.library import PLANTS
    from rbsteer.mintime import min_time
    from rbsteer.simulate import parse_vector

    from . import load_one

    name = plant
    if design is not None:
        if plant is not None:
            raise RbsteerError("--plant names a built-in plant; with --design the design's plant and its "
                               "parameters are used")
        if inertia is not None:
            raise RbsteerError("--inertia sets the rigid body's moments; with --design the design's plant and its "
                               "parameters are used")
        d = load_one(design, load_timeout, on_stuck)
        plant, start = d.plant, tuple(d.x0)
        setpoint = getattr(d, "setpoint", None)  # an NMPC design's set point: its target state
    else:
        plant = PLANTS[name or "rigid-body"](parse_vector(inertia, 3, "--inertia"))
        start, setpoint = plant.x0, None
    bounds = {i.bound for i in plant.inputs if i.bound is not None}
    if tau_max is None:
        if len(bounds) == 1 and all(i.bound is not None for i in plant.inputs):
            tau_max = float(next(iter(bounds)))
        elif design is None and name in (None, "rigid-body"):
            tau_max = 50.0
        else:
            raise RbsteerError(f"plant {plant.name} declares no single bound on its inputs "
                               f"({', '.join(plant.input_names)}): pass --tau-max")
    x0 = parse_vector(x0, plant.nx, "--x0") or start
    res = min_time(plant, x0, tau_max, radius=radius, intervals=intervals, target=setpoint)
    if plot:
        from rbsteer.plots import plot_mintime

        plot_mintime(res, plant, plot)
    if json:
        emit(_json.dumps(res.as_dict(), indent=2))
        return Report(0, {"result": res})
    x_unit = ", ".join(sorted({st.unit for st in plant.states}))
    u_unit = ", ".join(sorted({i.unit for i in plant.inputs}))
    name = "tau" if design is None and name in (None, "rigid-body") else ", ".join(plant.input_names)
    if setpoint is None:
        target = f"|x| <= {radius:g} {x_unit}" if radius > 0 else "the origin"
    else:
        target = (f"|x - set point| <= {radius:g} {x_unit}" if radius > 0 else "the set point") + f" {tuple(setpoint)}"
    emit(f"minimum time to {target} from x0 = {tuple(x0)} at |{name}| <= {tau_max:g} {u_unit}: {res.t_min:.6f} s "
         f"({intervals} intervals, {res.converged} of {res.guesses} initial guesses converged)")
    for name, times in res.switches_by_input.items():
        emit(f"  {name} switches at: {', '.join(f'{t:.4f}' for t in times) or 'never'} s")
    emit(f"  end-point error (CVODES on the optimal input): {res.end_error:.3g} {x_unit}")
    return Report(0, {"result": res})

"""`rbsteer simulate`: one closed-loop run of any kind of design; its summary, a plot and a CSV."""

from __future__ import annotations

from . import Report, load_one, say

__all__ = ["run"]


def run(design, x0=None, xi0=None, inertia=None, gains=None, t_final=None, mode=None, dt=None, body=None,
        tau_max=None, noise=None, seed=0, tol=None, delay=None, world=None, plot=None, csv=None, load_timeout=None,
        on_stuck=None, emit=say) -> Report:
    """The options as the command line names them (``inertia``: the plant's parameters, as text; None: the
    ``world``'s value, `rbsteer.world`). In a world with a body spread and no ``--body``, the true body is
    drawn from ``seed`` as the first run of ``rbsteer sweep --seed S`` draws it; ``seed`` also seeds the noise."""
    from rbsteer import kinds
    from rbsteer.campaign import draw_body
    from rbsteer.simulate import parse_gains, parse_vector
    from rbsteer.world import WORLDS, resolve

    d = load_one(design, load_timeout, on_stuck)
    n_params = len(d.plant.params)
    part = kinds.part(d)
    w = resolve(world, t_final=t_final, tau_max=tau_max, noise=noise, tol=tol, delay=delay, mode=mode)
    plant_params = parse_vector(inertia, n_params, "--inertia")
    body = parse_vector(body, n_params, "--body")
    given_body = body is not None
    if body is None and w["body_spread"] > 0:
        body = draw_body(d.plant, plant_params if plant_params is not None else d.plant.numeric_values,
                         w["body_spread"], seed)
    if world not in (None, "ideal"):
        drawn = (f"; the true body ({', '.join(d.plant.param_names)}) = ({', '.join(f'{v:.6g}' for v in body)}), "
                 f"drawn from --seed {seed}") if body is not None and w["body_spread"] > 0 and not given_body else ""
        emit(f"world {world}: {WORLDS[world].summary}{drawn}")
    result = part.simulate(
        d, x0=parse_vector(x0, d.plant.nx, "--x0"), xi0=parse_vector(xi0, len(d.xi_names), "--xi0"),
        plant_params=plant_params, gains=parse_gains(gains, d) if gains else None, t_final=w["t_final"],
        mode=w["mode"], dt=dt, gyro_dt=w["gyro_dt"], body=body, tau_max=w["tau_max"], noise=w["noise"], seed=seed,
        tol=w["tol"], delay=w["delay"])
    if plot:
        part.plot(d, result, plot)
    if csv:
        part.write_csv(d, result, csv)
    for line in part.summary(d, result):
        emit(line)
    return Report(0, {"result": result})

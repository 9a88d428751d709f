"""`rbsteer simulate`: one closed-loop run of any kind of design; its summary, a plot and a CSV."""

from __future__ import annotations

from . import Report, load_one, say

__all__ = ["run"]


def run(design, x0=None, xi0=None, inertia=None, gains=None, t_final=None, mode=None, dt=None, body=None,
        tau_max=None, noise=0.0, seed=0, tol=1e-3, delay=0, plot=None, csv=None, load_timeout=None, on_stuck=None,
        emit=say) -> Report:
    """The options as the command line names them (``inertia``: the plant's parameters, as text)."""
    from rbsteer import kinds
    from rbsteer.simulate import parse_gains, parse_vector

    d = load_one(design, load_timeout, on_stuck)
    n_params = len(d.plant.params)
    part = kinds.part(d)
    result = part.simulate(
        d, x0=parse_vector(x0, d.plant.nx, "--x0"), xi0=parse_vector(xi0, len(d.xi_names), "--xi0"),
        plant_params=parse_vector(inertia, n_params, "--inertia"), gains=parse_gains(gains, d), t_final=t_final,
        mode=mode, dt=dt, body=parse_vector(body, n_params, "--body"), tau_max=tau_max, noise=noise, seed=seed,
        tol=tol, delay=delay)
    if plot:
        part.plot(d, result, plot)
    if csv:
        part.write_csv(d, result, csv)
    for line in part.summary(d, result):
        emit(line)
    return Report(0, {"result": result})

"""Plots of closed-loop runs (matplotlib, the `plot` extra): states, errors, V and physical inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design.errors import RbsteerError

__all__ = ["pyplot", "plot_trajectory", "plot_mintime", "save"]

FORMATS = (".png", ".svg", ".pdf")


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend, or a clear error without it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RbsteerError("plotting needs matplotlib: pip install 'rbsteer[plot]'") from None
    return plt


def save(fig, path) -> None:
    """``fig`` to ``path`` (its suffix names the format), whole or not at all (`codegen.atomic`): an
    interrupted save leaves the file that was there."""
    from codegen.atomic import write_with

    path = Path(path)
    fmt = path.suffix.lower()
    if fmt not in FORMATS:
        raise RbsteerError(f"plot file {path} must end in {', '.join(FORMATS)}")
    try:
        write_with(path, lambda tmp: fig.savefig(tmp, format=fmt[1:], dpi=120, bbox_inches="tight",
                                                 metadata={"Software": None} if fmt == ".png" else None))
    finally:
        pyplot().close(fig)


def plot_trajectory(traj, path) -> None:
    """A panel each: the states, the error variables, V (log scale), the physical inputs; names and units
    from the design's plant (a design without error variables or V, such as an NMPC, has no such panel)."""
    if Path(path).suffix.lower() not in FORMATS:
        raise RbsteerError(f"plot file {path} must end in {', '.join(FORMATS)}")
    plt = pyplot()
    u = traj.units
    xs = [f"x{k}" for k in range(len(traj.state_panels))] or ["x"]
    panels = xs + (["e"] if traj.error_names else []) + (["V"] if traj.V is not None else []) + ["tau"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.5 * len(panels)), sharex=True)
    ax = dict(zip(panels, axes))
    for k, (quantity, unit, series) in enumerate(traj.state_panels):
        for label, values in series:
            ax[f"x{k}"].plot(traj.t, values, label=label)
        ax[f"x{k}"].set_ylabel(f"{quantity} [{unit}]")
    if not traj.state_panels:
        for i, n in enumerate(traj.state_names):
            ax["x"].plot(traj.t, traj.x[:, i], label=n)
        ax["x"].set_ylabel(f"{traj.state_quantity} [{_units(u, traj.state_names)}]")
    for i, n in enumerate(traj.error_names):
        ax["e"].plot(traj.t, traj.e[:, i], label=n)
    if "e" in ax:
        ax["e"].set_ylabel(f"error variables [{_units(u, ['e:' + n for n in traj.error_names])}]")
    if "V" in ax:
        ax["V"].semilogy(traj.t, np.maximum(traj.V, 1e-300))
        ax["V"].set_ylabel(f"V [{u['V']}]")
    for i, n in enumerate(traj.input_names):
        ax["tau"].plot(traj.t, traj.tau[:, i], label=n)
    ax["tau"].set_ylabel(f"{traj.input_quantity} [{_units(u, traj.input_names)}]")
    ax["tau"].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper right", fontsize=8, ncol=4)
    fig.suptitle(f"{traj.design}, {traj.mode} closed loop")
    save(fig, path)


def plot_mintime(res, plant, path) -> None:
    """Two panels of a `rbsteer.mintime.MinTime`: the states on the grid and the piecewise-constant inputs."""
    if Path(path).suffix.lower() not in FORMATS:
        raise RbsteerError(f"plot file {path} must end in {', '.join(FORMATS)}")
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, s in enumerate(plant.states):
        ax[0].plot(res.t, res.x[:, i], label=s.name)
    ax[0].set_ylabel(f"{plant.state_quantity} [{plant.states[0].unit}]")
    for k, inp in enumerate(plant.inputs):
        ax[1].step(res.t, np.append(res.tau[:, k], res.tau[-1, k]), where="post", label=inp.name)
    ax[1].set_ylabel(f"{plant.input_quantity} [{plant.inputs[0].unit}]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8, ncol=4)
    fig.suptitle(f"minimum time {res.t_min:.4f} s")
    save(fig, path)


def _units(units: dict, names) -> str:
    """The one unit of ``names``, or their units in order when they differ."""
    got = [units[n] for n in names]
    return got[0] if len(set(got)) == 1 else ", ".join(got)

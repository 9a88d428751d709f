"""`rbsteer figures`: the paper's Figures 2-5 reproduced, and the x3 and smooth-steering figures.

Every curve is a continuous closed-loop run (rbsteer.simulate, CVODES) with the
default inertia diag(900, 800, 600) kg m^2 and the designs' default states.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design.errors import RbsteerError
from design.library import builtin
from design.rigid_body import DEFAULT_INERTIA, coupling

from .plots import pyplot, save
from .simulate import make_setup, simulate

__all__ = ["INITIAL_CONDITIONS", "FIGURES", "write_figures"]

#: The "several initial conditions" of Figs. 3 and 5 (the paper does not print its own).
INITIAL_CONDITIONS = ((0.5, 0.5, 0.5), (-0.4, 0.6, 0.3), (0.8, -0.3, -0.5), (0.2, 0.1, -0.8))
T_PAPER = 20.0
_J12 = coupling(*DEFAULT_INERTIA)[2]


def _run(name, x0, t_final):
    return simulate(make_setup(builtin(name), x0=x0, t_final=t_final))


def _states_and_errors(name, x0s, title, path):
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    styles = ["-", "--", ":", "-."]
    for k, x0 in enumerate(x0s):
        tr = _run(name, x0, T_PAPER)
        for i in range(3):
            ax[0].plot(tr.t, tr.x[:, i], styles[k % 4], color=f"C{i}", label=f"x{i + 1}" if k == 0 else None)
        for i, n in enumerate(tr.error_names[:3]):
            ax[1].plot(tr.t, tr.e[:, i], styles[k % 4], color=f"C{i + 3}", label=n if k == 0 else None)
    ax[0].set_ylabel("angular velocity [rad/s]")
    ax[1].set_ylabel("error variables [rad/s]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8, ncol=3)
    if len(x0s) > 1:
        ax[0].set_title("initial conditions: " + "; ".join(str(x) for x in x0s) + " (line styles in order)",
                        fontsize=8)
    fig.suptitle(title)
    save(fig, path)


def fig2(path):
    _states_and_errors("paper-known", INITIAL_CONDITIONS[:1], "Fig. 2: known inertia, x(0) = (0.5, 0.5, 0.5)", path)


def fig3(path):
    _states_and_errors("paper-known", INITIAL_CONDITIONS, "Fig. 3: known inertia, several initial conditions", path)


def fig4(path):
    _states_and_errors("paper-adaptive", INITIAL_CONDITIONS[:1],
                       "Fig. 4: unknown inertia (adaptive), x(0) = (0.5, 0.5, 0.5)", path)


def fig5(path):
    _states_and_errors("paper-adaptive", INITIAL_CONDITIONS,
                       "Fig. 5: unknown inertia (adaptive), several initial conditions", path)


def fig_x3(path):
    """x3(t) and -eta(t) meet on the equilibrium line x3 = -eta; the known case's exact limit dashed."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for a, name in zip(ax, ("paper-known", "paper-adaptive")):
        for k, x0 in enumerate(INITIAL_CONDITIONS):
            tr = _run(name, x0, 40.0)
            a.plot(tr.t, tr.x[:, 2], color=f"C{k}", label=f"x3, x(0) = {x0}")
            a.plot(tr.t, -tr.xi[:, 0], ":", color=f"C{k}")
            a.annotate(f"{tr.x[-1, 2]:.4f}", (tr.t[-1], tr.x[-1, 2]), fontsize=8, xytext=(3, 0),
                       textcoords="offset points", va="center")
            if name == "paper-known":
                a.axhline(x0[2] - _J12 * x0[0] ** 2 / 2, color=f"C{k}", lw=0.8, ls="--")
        a.axhline(0.0, color="k", lw=0.6)
        a.set_title(f"{name}: x3 (solid), -eta (dotted)" + (", exact limit (dashed)" if name == "paper-known" else ""),
                    fontsize=9)
        a.set_xlabel("time [s]")
        a.grid(True, alpha=0.3)
    ax[0].set_ylabel("x3 [rad/s]")
    ax[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("x3 does not go to 0: every point x1 = x2 = theta_tilde = 0, x3 = -eta is a closed-loop "
                 "equilibrium (rbsteer verify)", fontsize=10)
    save(fig, path)


def fig_smooth(path):
    """smooth-steering: states, V on a log scale, and |x3| against (2 k t)^(-1/2)."""
    plt = pyplot()
    d = builtin("smooth-steering")
    k = d.default_gains["k"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for n, x0 in enumerate(INITIAL_CONDITIONS):
        tr = _run("smooth-steering", x0, d.t_final)
        if n == 0:
            for i in range(3):
                ax[0].plot(tr.t, tr.x[:, i], label=f"x{i + 1}")
        ax[1].semilogy(tr.t, np.maximum(tr.V, 1e-300), color=f"C{n}", label=f"x(0) = {x0}")
        ax[2].loglog(tr.t[1:], np.abs(tr.x[1:, 2]), color=f"C{n}")
    t = np.logspace(0, np.log10(d.t_final), 50)
    ax[2].loglog(t, (2 * k * t) ** -0.5, "k--", label="(2 k t)$^{-1/2}$, centre manifold")
    ax[0].set_title(f"x(0) = {INITIAL_CONDITIONS[0]}", fontsize=9)
    ax[0].set_ylabel("angular velocity [rad/s]")
    ax[1].set_ylabel("V [(rad/s)$^2$]")
    ax[2].set_ylabel("|x3| [rad/s]")
    for a in ax:
        a.set_xlabel("time [s]")
        a.grid(True, alpha=0.3, which="both")
        a.legend(fontsize=7)
    fig.suptitle("smooth-steering: all three rates go to 0, x3 slowly (not exponentially)", fontsize=10)
    save(fig, path)


#: file name -> function(path)
FIGURES = {
    "fig2-known.png": fig2,
    "fig3-known-several.png": fig3,
    "fig4-adaptive.png": fig4,
    "fig5-adaptive-several.png": fig5,
    "x3-equilibrium-line.png": fig_x3,
    "smooth-steering.png": fig_smooth,
}


def write_figures(out) -> list[Path]:
    """Every figure of `FIGURES` into ``out``, each file written whole or not at all."""
    if str(out) == "":
        raise RbsteerError("--out is empty: name the figure folder (`.` for this one)")
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RbsteerError(f"cannot create figure folder {out}: {exc.strerror}") from None
    written = []
    for name, fn in FIGURES.items():
        fn(out / name)
        written.append(out / name)
    return written

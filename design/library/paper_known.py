"""`paper-known`: the backstepping law of eqs. (3)-(12), inertia known.

The paper writes u2 = x3 - J31 x1 x3 + theta with theta = theta_hat - theta_ss +
theta_tilde, and updates theta_hat. Only the difference eta = theta_hat - theta_ss
ever enters the closed loop (in u2, in alpha2 = -2 z1 - eta and in z2 =
x3 + 2 z1 + eta), and theta_ss is a constant, so eta' = theta_hat'. The
controller state is therefore xi = (eta, theta_tilde), and theta_ss is absorbed
into the initial value eta(0) = theta_hat(0) - theta_ss. The default eta(0) = 0
is the natural start theta_hat(0) = theta_ss.
"""

from __future__ import annotations

from ..spec import Design

__all__ = ["make"]


def errors(x, xi, p):
    """The paper's error variables (x1, z1, z2, theta_tilde)."""
    x1, x2, x3 = x
    eta, theta_tilde = xi
    z1 = x2 + x1  # z1 = x2 - alpha1, alpha1 = -x1
    z2 = x3 + 2 * z1 + eta  # z2 = x3 - alpha2, alpha2 = -2 z1 - eta
    return (x1, z1, z2, theta_tilde)


def control(x, xi, p):
    """u1 of eq. (4) and u2 of eq. (7)."""
    x1, x2, x3 = x
    eta, theta_tilde = xi
    u1 = x2 - p["J23"] * x2 * x3
    u2 = x3 - p["J31"] * x1 * x3 + eta + theta_tilde
    return (u1, u2)


def update(x, xi, p):
    """theta_hat' (= eta') and theta_tilde' as chosen before eq. (11)."""
    x1, x2, _ = x
    _, z1, z2, theta_tilde = errors(x, xi, p)
    eta_dot = -p["J12"] * x1 * x2 - 3 * z2 + z1 + 2 * x1
    theta_tilde_dot = -z1 - 2 * z2 - theta_tilde
    return (eta_dot, theta_tilde_dot)


def V(e, p):
    x1, z1, z2, theta_tilde = e
    return (x1**2 + z1**2 + z2**2 + theta_tilde**2) / 2


def vdot(e, p):
    x1, z1, z2, theta_tilde = e
    return -(x1**2) - z1**2 - z2**2 - theta_tilde**2


def make(plant=None) -> Design:
    """The paper's known-parameter design; ``plant`` defaults to a free body."""
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="paper-known",
        description="Backstepping with known inertia, eqs. (3)-(12) of the paper",
        xi_names=("eta", "theta_tilde"),
        xi0=(0.0, 0.0),
        xi_doc=(
            "eta = theta_hat - theta_ss, the paper's theta_hat shifted by its assumed steady state",
            "theta_tilde, the paper's second adaptation signal",
        ),
        control=control,
        update=update,
        error_names=("x1", "z1", "z2", "theta_tilde"),
        errors=errors,
        V=V,
        vdot=vdot,
        law_params=("J23", "J31", "J12"),
        claims=("vdot", "v-positive", "convergence", "larc", "saturation-region", "sampled", "dt-rule"),
        paper="known",
        notes=__doc__,
        **kwargs,
    )

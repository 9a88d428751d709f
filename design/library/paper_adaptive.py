"""`paper-adaptive`: the adaptive backstepping law of eqs. (13)-(22), inertia unknown.

The controller estimates J23, J31, J12 (xi = eta, theta_tilde, J23_hat, J31_hat,
J12_hat) and reads none of the true couplings: the design declares no law
parameters, so a law that reads one is refused when the design is built. As in
`paper-known`, eta = theta_hat - theta_ss. The law is exact only when u enters
with unit gain, i.e. the torque tau_i = j_i u_i is applied with the true j_i.
"""

from __future__ import annotations

from ..spec import Design

__all__ = ["make"]


def _z(x, xi):
    x1, x2, x3 = x
    eta = xi[0]
    z1 = x2 + x1
    z2 = x3 + 2 * z1 + eta
    return z1, z2


def errors(x, xi, p):
    """(x1, z1, z2, theta_tilde) and the parameter errors J_tilde = J - J_hat."""
    z1, z2 = _z(x, xi)
    _, theta_tilde, J23_hat, J31_hat, J12_hat = xi
    return (x[0], z1, z2, theta_tilde, p["J23"] - J23_hat, p["J31"] - J31_hat, p["J12"] - J12_hat)


def control(x, xi, p):
    """u1 before eq. (13) and u2 before eq. (16), with the estimated couplings."""
    x1, x2, x3 = x
    eta, theta_tilde, J23_hat, J31_hat, _ = xi
    u1 = x2 - J23_hat * x2 * x3
    u2 = x3 - J31_hat * x1 * x3 + eta + theta_tilde
    return (u1, u2)


def update(x, xi, p):
    """The five update laws chosen before eq. (21)."""
    x1, x2, x3 = x
    _, theta_tilde, _, _, J12_hat = xi
    z1, z2 = _z(x, xi)
    return (
        -J12_hat * x1 * x2 - 3 * z2 + z1 + 2 * x1,
        -z1 - 2 * z2 - theta_tilde,
        x1 * x2 * x3 + z1 * x2 * x3 + 2 * z2 * x2 * x3,
        z1 * x1 * x3 + 2 * z2 * x1 * x3,
        z2 * x1 * x2,
    )


def V(e, p):
    return sum(v**2 for v in e) / 2


def vdot(e, p):
    x1, z1, z2, theta_tilde = e[:4]
    return -(x1**2) - z1**2 - z2**2 - theta_tilde**2


def make(plant=None) -> Design:
    """The paper's unknown-parameter design; ``plant`` defaults to a free body."""
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="paper-adaptive",
        description="Adaptive backstepping with unknown inertia, eqs. (13)-(22) of the paper",
        xi_names=("eta", "theta_tilde", "J23_hat", "J31_hat", "J12_hat"),
        xi0=(0.0, 0.0, 0.0, 0.0, 0.0),
        xi_doc=(
            "eta = theta_hat - theta_ss, the paper's theta_hat shifted by its assumed steady state",
            "theta_tilde, the paper's second adaptation signal",
            "estimate of J23 = (j2 - j3)/j1",
            "estimate of J31 = (j3 - j1)/j2",
            "estimate of J12 = (j1 - j2)/j3",
        ),
        control=control,
        update=update,
        error_names=("x1", "z1", "z2", "theta_tilde", "J23_tilde", "J31_tilde", "J12_tilde"),
        errors=errors,
        V=V,
        vdot=vdot,
        law_params=(),
        claims=("vdot", "v-positive", "convergence", "larc", "saturation-region", "sampled", "dt-rule"),
        paper="adaptive",
        units=tuple((n, "1") for n in ("J23_hat", "J31_hat", "J12_hat", "J23_tilde", "J31_tilde", "J12_tilde")),
        notes=__doc__,
        **kwargs,
    )

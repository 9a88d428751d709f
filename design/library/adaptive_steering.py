"""`adaptive-steering`: smooth-steering with the couplings unknown, estimated (rbsteer's own, not in the paper).

smooth-steering's virtual control x2 = -(k/J12) x3^2 divides by J12. Here
rho_hat estimates rho = 1/J12 and J23_hat, J31_hat, J12_hat the couplings in
the regressors (J12 appears twice, as 1/J12 and as J12: overparametrised). With

    e1 = x1 - x3,   e2 = x2 + k rho_hat x3^2,
    V = (x3^2 + e1^2 + e2^2)/2 + J12 rho_tilde^2 / (2 gamma) + |J_tilde|^2 / 2,

the updates rho_hat' = gamma k x1 x3^3, J23_hat' = x2 x3 e1,
J31_hat' = x1 x3 e2, J12_hat' = -x1 x2 e1 + 2 k rho_hat x1 x2 x3 e2 + x1 x3 e2
and the law below give, exactly, V-dot = -k x3^4 - c1 e1^2 - c2 e2^2. V is
positive definite only if J12 > 0 (j1 > j2): the sign of J12, the "control
direction" of the x3 subsystem, must be known, as in every adaptive backstepping
with an unknown virtual-control gain. Then x3, e1, e2 -> 0 (V-dot <= 0 bounds
every signal; Barbalat on the uniformly continuous -V-dot), so x1 = e1 + x3 -> 0
and x2 = e2 - k rho_hat x3^2 -> 0: x -> 0 with the inertia unknown. The
estimates converge to some values, not necessarily the true ones.
"""

from __future__ import annotations

from ..spec import Design, Gain

__all__ = ["make"]


def errors(x, xi, p):
    x1, x2, x3 = x
    rho_hat, J23_hat, J31_hat, J12_hat = xi
    return (x3, x1 - x3, x2 + p["k"] * rho_hat * x3**2,
            1 / p["J12"] - rho_hat, p["J23"] - J23_hat, p["J31"] - J31_hat, p["J12"] - J12_hat)


def _rho_dot(x, p):
    x1, _, x3 = x
    return p["gamma"] * p["k"] * x1 * x3**3


def control(x, xi, p):
    x1, x2, x3 = x
    rho_hat, J23_hat, J31_hat, J12_hat = xi
    k = p["k"]
    e1, e2 = x1 - x3, x2 + k * rho_hat * x3**2
    u1 = -J23_hat * x2 * x3 + J12_hat * x1 * x2 - p["c1"] * e1 + k * x3**3
    u2 = (-J31_hat * x1 * x3 - k * _rho_dot(x, p) * x3**2 - 2 * k * rho_hat * J12_hat * x1 * x2 * x3
          - p["c2"] * e2 - J12_hat * x1 * x3)
    return (u1, u2)


def update(x, xi, p):
    x1, x2, x3 = x
    rho_hat = xi[0]
    k = p["k"]
    e1, e2 = x1 - x3, x2 + k * rho_hat * x3**2
    return (_rho_dot(x, p), x2 * x3 * e1, x1 * x3 * e2,
            -x1 * x2 * e1 + 2 * k * rho_hat * x1 * x2 * x3 * e2 + x1 * x3 * e2)


def V(e, p):
    x3, e1, e2, rho_tilde, J23_tilde, J31_tilde, J12_tilde = e
    return ((x3**2 + e1**2 + e2**2) / 2 + p["J12"] * rho_tilde**2 / (2 * p["gamma"])
            + (J23_tilde**2 + J31_tilde**2 + J12_tilde**2) / 2)


def vdot(e, p):
    x3, e1, e2 = e[:3]
    return -p["k"] * x3**4 - p["c1"] * e1**2 - p["c2"] * e2**2


def make(plant=None) -> Design:
    """The adaptive steering law; ``plant`` defaults to a free body."""
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="adaptive-steering",
        description="Smooth steering of x to 0 with the inertia unknown, estimated (rbsteer's own)",
        xi_names=("rho_hat", "J23_hat", "J31_hat", "J12_hat"),
        xi0=(1.0, 0.0, 0.0, 0.0),
        xi_doc=("estimate of rho = 1/J12 = j3/(j1 - j2)", "estimate of J23 = (j2 - j3)/j1",
                "estimate of J31 = (j3 - j1)/j2", "estimate of J12 = (j1 - j2)/j3"),
        control=control,
        update=update,
        error_names=("x3", "e1", "e2", "rho_tilde", "J23_tilde", "J31_tilde", "J12_tilde"),
        errors=errors,
        V=V,
        vdot=vdot,
        law_params=(),
        gains=(
            Gain("k", 1.0, doc="x3 steering gain", unit="s/rad^2"),
            Gain("c1", 1.0, doc="e1 decay rate", unit="1/s"),
            Gain("c2", 1.0, doc="e2 decay rate", unit="1/s"),
            Gain("gamma", 1.0, doc="adaptation gain of rho_hat", unit="1"),
        ),
        # Not claimed: `convergence` (V-dot is only semidefinite, not in the estimates, and the equilibria are
        # a polynomial system SymPy does not solve in time; the Barbalat argument is in the notes);
        # `saturation-region` (its ball would be centred at x = 0, xi = 0, not at the equilibrium, and the
        # 7-dimensional branch and bound takes over a minute); `sampled` (its 'V settles to half' test
        # cannot pass while V keeps the parameter errors: see docs/findings.md).
        claims=("vdot", "v-positive", "larc", "dt-rule"),
        units=tuple((n, "1") for n in ("rho_hat", "J23_hat", "J31_hat", "J12_hat", "rho_tilde", "J23_tilde",
                                       "J31_tilde", "J12_tilde")),
        notes=__doc__,
        t_final=200.0,
        **kwargs,
    )

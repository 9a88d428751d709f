"""`paper-adaptive-robust`: the paper's adaptive law of eqs. (13)-(22) with sigma-modification of the estimates.

Under measurement noise the paper's estimates J23_hat, J31_hat drift without
bound (the noise's second moment feeds the regressor in one direction). Here
each estimate leaks towards 0 at the rate sigma: J_hat' = (the paper's rate) -
sigma J_hat. Then, exactly,

    V-dot = -x1^2 - z1^2 - z2^2 - theta_tilde^2 - sigma |J_tilde|^2 + sigma J_tilde . J,

with V the paper's. Completing the square, V-dot <= -2 lam V + beta with
lam = min(1, sigma)/2 and beta = sigma^2 |J|^2 / (4 (sigma - lam)): V, hence every
estimate, is uniformly ultimately bounded (claim `ultimate-bound`), for every
sigma > 0 and every body (|J_ij| <= 1 for a physical body, so |J|^2 <= 3). The
price: the estimates no longer need to settle at the paper's values, and the
V-dot proof no longer gives x1, z1, z2 -> 0 exactly, only into a ball whose size
grows with sigma |J|. Everything else is the paper's law (`paper_adaptive`).
"""

from __future__ import annotations

from ..spec import Design, Gain
from . import paper_adaptive as pa

__all__ = ["make"]


def update(x, xi, p):
    """The paper's five update laws, with -sigma J_hat added to the three estimate rates."""
    eta_dot, theta_tilde_dot, j23, j31, j12 = pa.update(x, xi, p)
    _, _, J23_hat, J31_hat, J12_hat = xi
    s = p["sigma"]
    return (eta_dot, theta_tilde_dot, j23 - s * J23_hat, j31 - s * J31_hat, j12 - s * J12_hat)


def vdot(e, p):
    x1, z1, z2, theta_tilde, J23_tilde, J31_tilde, J12_tilde = e
    s = p["sigma"]
    return (-(x1**2) - z1**2 - z2**2 - theta_tilde**2 - s * (J23_tilde**2 + J31_tilde**2 + J12_tilde**2)
            + s * (J23_tilde * p["J23"] + J31_tilde * p["J31"] + J12_tilde * p["J12"]))


def make(plant=None) -> Design:
    """The paper's adaptive design with sigma-modification; ``plant`` defaults to a free body."""
    base = pa.make(plant)
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="paper-adaptive-robust",
        description="The paper's adaptive backstepping, eqs. (13)-(22), with sigma-modification of the estimates",
        xi_names=base.xi_names,
        xi0=base.xi0,
        xi_doc=base.xi_doc,
        control=pa.control,
        update=update,
        error_names=base.error_names,
        errors=pa.errors,
        V=pa.V,
        vdot=vdot,
        law_params=(),
        gains=(Gain("sigma", 0.05, doc="leakage rate of the coupling estimates (sigma-modification)", unit="1/s"),),
        # no `convergence`: the equilibria of this loop are a polynomial system SymPy does not solve in time
        claims=("vdot", "v-positive", "larc", "saturation-region", "sampled", "ultimate-bound", "dt-rule"),
        units=base.units,
        notes=__doc__,
        **kwargs,
    )

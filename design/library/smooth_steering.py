"""`smooth-steering`: a smooth law that steers all three rates to 0 (not in the paper).

With e1 = x1 - x3 and e2 = x2 + (k/J12) x3^2 the law makes e1' = -c1 e1 + k x3^3
and e2' = -c2 e2 - J12 x1 x3, so that V = (x3^2 + e1^2 + e2^2)/2 has the claimed
V-dot = -k x3^4 - c1 e1^2 - c2 e2^2. It divides by J12, so it needs j1 != j2.
On the centre manifold x3' ~ -k x3^3: convergence of x3 is slow, not exponential.
"""

from __future__ import annotations

from ..spec import Design, Gain

__all__ = ["make"]


def errors(x, xi, p):
    x1, x2, x3 = x
    return (x3, x1 - x3, x2 + (p["k"] / p["J12"]) * x3**2)


def control(x, xi, p):
    x1, x2, x3 = x
    _, e1, e2 = errors(x, xi, p)
    k, J12 = p["k"], p["J12"]
    u1 = -p["J23"] * x2 * x3 + J12 * x1 * x2 - p["c1"] * e1 + k * x3**3
    u2 = -p["J31"] * x1 * x3 - 2 * k * x1 * x2 * x3 - p["c2"] * e2 - J12 * x1 * x3
    return (u1, u2)


def update(x, xi, p):
    return ()


def V(e, p):
    x3, e1, e2 = e
    return (x3**2 + e1**2 + e2**2) / 2


def vdot(e, p):
    x3, e1, e2 = e
    return -p["k"] * x3**4 - p["c1"] * e1**2 - p["c2"] * e2**2


def make(plant=None) -> Design:
    """The smooth steering law; ``plant`` defaults to a free body."""
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="smooth-steering",
        description="Smooth static feedback steering x to 0 (rbsteer's own, not in the paper)",
        xi_names=(),
        xi0=(),
        control=control,
        update=update,
        error_names=("x3", "e1", "e2"),
        errors=errors,
        V=V,
        vdot=vdot,
        law_params=("J23", "J31", "J12"),
        # every default claim, and the rule on step's dt (dt c1 < 2 and dt c2 < 2)
        claims=("vdot", "v-positive", "convergence", "larc", "saturation-region", "sampled", "dt-rule"),
        gains=(
            Gain("k", 1.0, doc="x3 steering gain", unit="s/rad^2"),
            Gain("c1", 1.0, doc="e1 decay rate", unit="1/s"),
            Gain("c2", 1.0, doc="e2 decay rate", unit="1/s"),
        ),
        notes=__doc__,
        t_final=200.0,  # x3 decays like (2 k t)^(-1/2): slow by design
        **kwargs,
    )

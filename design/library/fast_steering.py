"""`fast-steering`: a homogeneous closed-form law that steers all three rates to 0 near the torque limit.

rbsteer's own, not in the paper. The minimum-time solution ends with x1 and x2
falling linearly to 0 while x3 falls like their integral's integral, so that
x1, x2 ~ |x3|^(1/3) there (`rbsteer mintime`). This law copies that shape: with
r = (x3^2 + eps^2)^(1/6) (about |x3|^(1/3), smooth, and never below eps^(1/3))
it drives

    x1 towards alpha = a (r - eps^(1/3))     (even in x3, 0 at x3 = 0)
    x2 towards beta  = -(b / J12) x3 / r^2   (odd in x3)

so that x3' = J12 alpha beta + ... = -a b x3 (r - eps^(1/3)) / r^2 + ... has the
sign of -x3 and the size |x3|^(2/3): the decay of x3 speeds up as x3 shrinks,
where smooth-steering's x3^3 slows down. The errors e1 = x1 - alpha and
e2 = x2 - beta decay at the rate c / r, which rises as x3 shrinks too. The law is
homogeneous of degree 0 in the torque (x1, x2 of weight 1, x3 of weight 3), so
its demand does not grow as the state shrinks; eps caps the gains at
c / eps^(1/3) so that a sampled loop stays stable. With

    e1' = -(c/r) e1 - J12 x3 beta,   e2' = -(c/r) e2 - J12 x3 x1,

V = (x3^2 + e1^2 + e2^2)/2 has V-dot = -a b x3^2 (r - eps^(1/3)) / r^2 - (c/r)(e1^2 + e2^2),
negative except at x3 = e1 = e2 = 0 (r >= eps^(1/3)). The error map
(x3, x1 - alpha(x3), x2 - beta(x3)) is triangular, so a global change of
coordinates, alpha(0) = beta(0) = 0, and V is radially unbounded in it: V is
positive definite in x, and x -> 0 from every state (Lyapunov). It divides by J12,
so it needs j1 != j2. The torque bound is not part of the law: an actuator that clips
(`rbsteer simulate --tau-max`) leaves the Lyapunov argument while it clips.
"""

from __future__ import annotations

import sympy as sp

from ..spec import Design, Gain

__all__ = ["make", "root"]


def root(w, n: int):
    """w^(1/n) for every backend: an exact rational power for SymPy, a float power otherwise."""
    return w ** sp.Rational(1, n) if isinstance(w, sp.Basic) else w ** (1.0 / n)


def _r(x3, p):
    """r = (x3^2 + eps^2)^(1/6), and w = x3^2 + eps^2."""
    w = x3**2 + p["eps"] ** 2
    return root(w, 6), w


def targets(x3, p):
    """(alpha, beta, alpha', beta'): the targets of x1 and x2 and their derivatives in x3."""
    r, w = _r(x3, p)
    r0 = root(p["eps"], 3)
    a, b, J12 = p["a"], p["b"], p["J12"]
    alpha = a * (r - r0)
    beta = -(b / J12) * x3 / r**2
    dalpha = a * x3 * r / (3 * w)  # dr/dx3 = x3 r / (3 w)
    dbeta = -(b / J12) * (1 - 2 * x3**2 / (3 * w)) / r**2
    return alpha, beta, dalpha, dbeta


def errors(x, xi, p):
    x1, x2, x3 = x
    alpha, beta, _, _ = targets(x3, p)
    return (x3, x1 - alpha, x2 - beta)


def control(x, xi, p):
    x1, x2, x3 = x
    alpha, beta, dalpha, dbeta = targets(x3, p)
    r, _ = _r(x3, p)
    e1, e2 = x1 - alpha, x2 - beta
    J12 = p["J12"]
    x3_dot = J12 * x1 * x2
    e1_dot = -(p["c"] / r) * e1 - J12 * x3 * beta
    e2_dot = -(p["c"] / r) * e2 - J12 * x3 * x1
    u1 = e1_dot + dalpha * x3_dot - p["J23"] * x2 * x3
    u2 = e2_dot + dbeta * x3_dot - p["J31"] * x1 * x3
    return (u1, u2)


def update(x, xi, p):
    return ()


def V(e, p):
    x3, e1, e2 = e
    return (x3**2 + e1**2 + e2**2) / 2


def vdot(e, p):
    x3, e1, e2 = e
    r, _ = _r(x3, p)
    r0 = root(p["eps"], 3)
    return -p["a"] * p["b"] * x3**2 * (r - r0) / r**2 - (p["c"] / r) * (e1**2 + e2**2)


def make(plant=None) -> Design:
    """The fast steering law; ``plant`` defaults to a free body."""
    kwargs = {} if plant is None else {"plant": plant}
    return Design(
        name="fast-steering",
        description="Homogeneous static feedback steering x to 0 near the torque limit (rbsteer's own)",
        xi_names=(),
        xi0=(),
        control=control,
        update=update,
        error_names=("x3", "e1", "e2"),
        errors=errors,
        V=V,
        vdot=vdot,
        law_params=("J23", "J31", "J12"),
        # v-positive and convergence hold by the argument in the module docstring (the error map is
        # triangular, so a global change of coordinates, and V-dot is negative definite in it), but
        # the checks invert only polynomial error maps and classify only polynomial V-dots: claimed,
        # they would read "fails" and "undecided" for a reason that is the checker's, not the law's.
        claims=("vdot", "larc", "dt-rule"),
        gains=(
            Gain("a", 0.6, doc="x1 target: a (r - eps^(1/3))", unit="(rad/s)^(2/3)"),
            Gain("b", 0.2, doc="x2 target: -(b/J12) x3 / r^2", unit="(rad/s)^(2/3)"),
            Gain("c", 0.2, doc="e1, e2 decay rate times r", unit="(rad/s)^(1/3)/s"),
            Gain("eps", 1e-9, doc="smoothing of |x3|: r = (x3^2 + eps^2)^(1/6)", unit="rad/s"),
        ),
        notes=__doc__,
        t_final=60.0,
        **kwargs,
    )

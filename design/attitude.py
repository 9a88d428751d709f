"""The rigid body's attitude and angular velocity, with torques on two (or three) principal axes: re-pointing.

The state is the attitude relative to the target attitude, as modified Rodrigues
parameters s = e tan(theta / 4) (rotation angle theta about the unit axis e; s = 0 at
the target, |s| <= 1 for |theta| <= 180 degrees), and the angular velocity x in
principal axes. Both halves are polynomial, so every check that needs a polynomial
field serves this plant (Schaub and Junkins, *Analytical Mechanics of Space Systems*,
the MRP kinematics)::

    s' = ((1 - |s|^2) I + 2 [s x] + 2 s s^T) x / 4,
    x1' = J23 x2 x3 + u1,   x2' = J31 x3 x1 + u2,   x3' = J12 x1 x2 (+ u3 with three torques),

with J23 = (j2 - j3)/j1, J31 = (j3 - j1)/j2, J12 = (j1 - j2)/j3 and u_i = tau_i / j_i, as in
`design.rigid_body`. Rest at the target is the origin, so a rest-to-rest slew is the
plant steered from x0 = (its start attitude, 0) to 0 (`rbsteer mintime --plant`).

The defaults are the asymmetric body of Betts' rest-to-rest benchmark (*Practical Methods
for Optimal Control*, the asymmetric rigid body: diag(5621, 4547, 2364) kg m^2, |tau_i| <= 50
N m) and its slew, 150 degrees about the first axis: s(0) = (tan(37.5 deg), 0, 0).

Examples
--------
>>> p = rigid_body_attitude((5621.0, 4547.0, 2364.0))
>>> p.name, p.nx, p.input_names, round(p.x0[0], 6)
('rigid-body-attitude', 6, ('tau1', 'tau2'), 0.767327)
>>> rigid_body_attitude(axes=(1, 2, 3)).name
'rigid-body-attitude-3'
"""

from __future__ import annotations

import math
from functools import cache

from .errors import DesignError
from .plant import Input, Plant, Signal
from .rigid_body import COUPLINGS, INERTIA_RULES, _checked, inertia_params

__all__ = ["BETTS_INERTIA", "BETTS_SLEW_DEG", "mrp_rates", "rigid_body_attitude"]

#: Betts' asymmetric rigid body, kg m^2, and the benchmark slew about its first axis, degrees.
BETTS_INERTIA = (5621.0, 4547.0, 2364.0)
BETTS_SLEW_DEG = 150.0
_AXES = ("1", "2", "3")


def mrp_rates(s, x) -> tuple:
    """s' for the modified Rodrigues parameters s and the angular velocity x (plain arithmetic)."""
    s1, s2, s3 = s
    x1, x2, x3 = x
    a = (1 - (s1 * s1 + s2 * s2 + s3 * s3)) / 4
    sx = (s1 * x1 + s2 * x2 + s3 * x3) / 2
    return (a * x1 + (s2 * x3 - s3 * x2) / 2 + s1 * sx,
            a * x2 + (s3 * x1 - s1 * x3) / 2 + s2 * sx,
            a * x3 + (s1 * x2 - s2 * x1) / 2 + s3 * sx)


def _drift(x, p):
    s, w = x[:3], x[3:]
    w1, w2, w3 = w
    return mrp_rates(s, w) + (p["J23"] * w2 * w3, p["J31"] * w3 * w1, p["J12"] * w1 * w2)


def rigid_body_attitude(inertia=BETTS_INERTIA, axes=(1, 2), torque_bound=50.0,
                        slew_deg: float = BETTS_SLEW_DEG) -> Plant:
    """The attitude plant with torques on principal ``axes`` (two of 1, 2, 3, or all three), as a `Plant`.

    ``inertia=None`` leaves the body free (proofs for every body); a numeric one (kg m^2) is validated.
    ``torque_bound`` (N m) is each torque's limit (`Input.bound`); x0 is at rest, ``slew_deg`` degrees
    from the target about the first principal axis.
    """
    axes = tuple(axes)
    if axes not in ((1, 2), (1, 3), (2, 3), (1, 2, 3)):
        raise DesignError(f"the attitude plant's torques act on two principal axes or all three, got {axes}")
    if not (isinstance(slew_deg, (int, float)) and math.isfinite(slew_deg) and abs(slew_deg) < 360):
        raise DesignError(f"the slew must be a finite angle below 360 degrees, got {slew_deg!r}")
    bound = None if torque_bound is None else float(torque_bound)
    return _plant(None if inertia is None else _checked(inertia), axes, bound, float(slew_deg))


@cache
def _plant(values, axes, bound, slew_deg) -> Plant:
    def fields(x, p):
        return tuple(tuple(1 if k == 2 + a else 0 for k in range(6)) for a in axes)

    which = " and ".join(_AXES[a - 1] for a in axes)
    return Plant(
        name="rigid-body-attitude" + ("-3" if len(axes) == 3 else ""),
        description=f"rigid body, attitude (MRP) and angular velocity, torques on principal axes {which}",
        states=tuple(Signal(f"s{a}", "1", f"modified Rodrigues parameter of the attitude from the target, "
                                          f"axis {a}") for a in _AXES)
        + tuple(Signal(f"x{a}", "rad/s", f"angular velocity about principal axis {a}") for a in _AXES),
        inputs=tuple(Input(f"tau{a}", "N m", f"u{a}", "rad/s^2", f"j{a}", f"torque about principal axis {a}",
                           bound=bound) for a in map(str, axes)),
        params=inertia_params(BETTS_INERTIA),
        derived=COUPLINGS,
        drift=_drift,
        input_fields=fields,
        rules=INERTIA_RULES,
        x0=(math.tan(math.radians(slew_deg) / 4), 0.0, 0.0, 0.0, 0.0, 0.0),
        values=values,
        state_quantity="attitude and angular velocity",
        input_quantity="torque",
        notes="MRP kinematics and Euler's equations in principal axes; u_i = tau_i / j_i.",
    )

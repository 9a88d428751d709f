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

from . import functions as _fn
from .errors import DesignError
from .fallback import Fallback
from .plant import Input, Plant, Signal
from .rigid_body import COUPLINGS, INERTIA_RULES, _checked, inertia_params

__all__ = ["ATTITUDE_SETTLE", "ATTITUDE_SOAK", "BETTS_INERTIA", "BETTS_SLEW_DEG", "POINTING_DEG", "attitude_error_deg",
           "attitude_fallback", "attitude_time_scale", "mrp_rates", "rigid_body_attitude"]

#: Betts' asymmetric rigid body, kg m^2, and the benchmark slew about its first axis, degrees.
BETTS_INERTIA = (5621.0, 4547.0, 2364.0)
BETTS_SLEW_DEG = 150.0
_AXES = ("1", "2", "3")

#: The pointing error under which a slew counts as done, degrees, with the rates below 1e-3 rad/s.
POINTING_DEG = 0.1


def _settle():
    from .settle import Settle

    # theta = 4 atan|s|, increasing in |s|: theta < 0.1 deg exactly where |s| < tan(0.1 deg / 4)
    return (Settle(3, math.tan(math.radians(POINTING_DEG) / 4), f"attitude error < {POINTING_DEG:g} deg",
                   signal=("attitude error", "deg", attitude_error_deg)),
            Settle(3, 1e-3, "|x| < 1e-3 rad/s", quantity="angular velocity"))


def attitude_error_deg(norm_s):
    """The rotation angle from the target, degrees, of MRPs of norm |s|: 4 atan|s| (numpy or floats)."""
    import numpy as np

    return np.degrees(4 * np.arctan(norm_s))


#: When the attitude plant has arrived: the attitude error below `POINTING_DEG` (|s| < tan(0.1 deg / 4) =
#: 4.363e-4, the rotation angle being 4 atan|s|) and the rates below 1e-3 rad/s (`design.settle.Settle`).
ATTITUDE_SETTLE = _settle()


def attitude_time_scale(x, q, tau_max):
    """The time a rest-to-rest slew needs, estimated from x, the principal moments q (name -> value) and the
    bound (plain arithmetic: SymPy, CasADi or floats): a bang-bang rotation about one axis through theta at
    full torque on the largest moment j, 2 sqrt(theta j / tau_max), theta = 4 atan|s|, plus the time to cancel
    the rates, j |x| / tau_max; at least 1 s. On Betts' body from the 150-degree slew: 34.31 s at 50 N m (the
    two-torque minimum time 34.30 s: the slew is about the largest, actuated, axis)."""
    j = _fn.fmax(_fn.fmax(q["j1"], q["j2"]), q["j3"])
    s2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    w2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5]
    slew = 2 * _fn.sqrt(4 * _fn.atan(_fn.sqrt(s2 + 1e-24)) * j / tau_max)
    return _fn.fmax(slew + j * _fn.sqrt(w2 + 1e-24) / tau_max, 1.0)


#: The runs claim ``no-spin-up`` checks the attitude monitor's switching on: Betts' slew on the model body, on a
#: body 10% off per axis, and on one with j1 < j2 (J12 the other sign from the model's); the measurement noise
#: 1e-4 (rad/s on the rates, MRP units on the attitude: 0.02 degree).
_BETTS_X0 = (math.tan(math.radians(BETTS_SLEW_DEG) / 4), 0.0, 0.0, 0.0, 0.0, 0.0)
ATTITUDE_SOAK = tuple((_BETTS_X0, factors, 1e-4, seed)
                      for seed, factors in enumerate(((1.0, 1.0, 1.0), (0.9, 1.1, 0.95), (0.75, 1.25, 1.0)), start=1))


def attitude_fallback(axes=(1, 2), **kw) -> Fallback:
    """The attitude plant's: E the kinetic energy (the attitude does no work), y the actuated rates.

    A slew must raise E from rest, and a re-planned slew can raise it above its cold plan's: from rest with
    0.1 rad/s about the unactuated axis (a start of claim ``closed-loop-time``) the run's peak E is 1.46 times
    the cold plan's envelope, and it settles in 53.8 s; the monitor's ``energy_ratio`` is 2 here (1.25 for
    the detumble). The shorter deadline while E is above its cold value is the long one here: from rest E
    starts at 0, so every slew is above it (with 1.5, gyro noise of 1e-4 handed Betts' slew on a body 10% off
    to the damping at 37 s, 19 degrees from the target, where without the noise it settles in 33.6 s)."""
    kw = {"energy_ratio": 2.0, "harm_deadline_ratio": 3.0, "cases": ATTITUDE_SOAK, **kw}
    names = [f"x{a}" for a in axes]
    return Fallback(storage=lambda x, q: (q["j1"] * x[3] ** 2 + q["j2"] * x[4] ** 2 + q["j3"] * x[5] ** 2) / 2,
                    outputs=lambda x, q: tuple(x[2 + a] for a in axes),
                    inertia=lambda q: tuple(q[f"j{a}"] for a in axes),
                    storage_text="(j1 x1^2 + j2 x2^2 + j3 x3^2)/2", outputs_text=f"({', '.join(names)})",
                    inertia_text=f"({', '.join(f'j{a}' for a in axes)})", **kw)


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

"""The rigid-body plant of eqs. (2)-(3): angular velocity in principal axes, torques on axes 1 and 2.

Written once as plain arithmetic, so the same functions build SymPy expressions,
CasADi SX and floats::

    x1' = J23 x2 x3 + u1,   x2' = J31 x3 x1 + u2,   x3' = J12 x1 x2,

with J23 = (j2 - j3)/j1, J31 = (j3 - j1)/j2, J12 = (j1 - j2)/j3 and the
normalised inputs u_i = tau_i / j_i (so tau1 = j1 u1, tau2 = j2 u2).
`rigid_body` makes it a `Plant` value; the paper's checks use the functions.
"""

from __future__ import annotations

from functools import cache

from .plant import Derived, Input, Parameter, Plant, Signal
from .rules import Rule, check_values, positive

__all__ = [
    "COUPLINGS",
    "COUPLING_NAMES",
    "DEFAULT_INERTIA",
    "INERTIA_NAMES",
    "INERTIA_RULES",
    "RigidBody",
    "coupling",
    "drift",
    "dynamics",
    "inertia_params",
    "input_fields",
    "rigid_body",
    "rigid_body_time_scale",
    "torques",
    "validate_inertia",
]

#: Default principal inertia, kg m^2: the spacecraft hub of Basilisk's attitude examples.
DEFAULT_INERTIA = (900.0, 800.0, 600.0)
INERTIA_NAMES = ("j1", "j2", "j3")
COUPLING_NAMES = ("J23", "J31", "J12")
_TRIANGLE = dict(label="the triangle inequality", consequence="no rigid body has these principal moments")
#: Principal moments of a real rigid body: each > 0, and the three triangle inequalities.
INERTIA_RULES = tuple(positive(n) for n in INERTIA_NAMES) + (
    Rule(("j1", "j2"), ">=", ("j3",), **_TRIANGLE),
    Rule(("j2", "j3"), ">=", ("j1",), **_TRIANGLE),
    Rule(("j3", "j1"), ">=", ("j2",), **_TRIANGLE),
)
_UNITS = dict.fromkeys(INERTIA_NAMES, "kg m^2")


def validate_inertia(j1, j2, j3) -> tuple:
    """Check that (j1, j2, j3) are the principal moments of a real rigid body.

    Raises
    ------
    InertiaError
        Naming the violated condition: a non-finite or non-positive moment, or a
        triangle inequality (j1 + j2 >= j3 and its two cyclic companions).
    """
    return check_values(INERTIA_NAMES, (j1, j2, j3), INERTIA_RULES, _UNITS, what="inertia")


def coupling(j1, j2, j3):
    """The Euler-equation coefficients (J23, J31, J12) of eq. (3)."""
    return ((j2 - j3) / j1, (j3 - j1) / j2, (j1 - j2) / j3)


def drift(x, J):
    """f(x) of eq. (2): the torque-free Euler equations, J = (J23, J31, J12)."""
    x1, x2, x3 = x
    J23, J31, J12 = J
    return (J23 * x2 * x3, J31 * x3 * x1, J12 * x1 * x2)


def input_fields():
    """g1 = e1 and g2 = e2 of eq. (2) (torques along principal axes 1 and 2)."""
    return ((1, 0, 0), (0, 1, 0))


def dynamics(x, u, J):
    """x' = f(x) + g1 u1 + g2 u2."""
    f = drift(x, J)
    g1, g2 = input_fields()
    return tuple(f[i] + g1[i] * u[0] + g2[i] * u[1] for i in range(3))


def torques(u, inertia):
    """Physical torques (tau1, tau2) in N m from normalised inputs: tau_i = j_i u_i."""
    return (inertia[0] * u[0], inertia[1] * u[1])


# The Plant's functions, module-level so that two rigid bodies with equal values are equal.
def _J23(p):
    return (p["j2"] - p["j3"]) / p["j1"]


def _J31(p):
    return (p["j3"] - p["j1"]) / p["j2"]


def _J12(p):
    return (p["j1"] - p["j2"]) / p["j3"]


def _drift(x, p):
    return drift(x, (p["J23"], p["J31"], p["J12"]))


def _input_fields(x, p):
    return input_fields()


def inertia_params(defaults) -> tuple:
    """The principal moments j1, j2, j3 as a plant's parameters, with their defaults (kg m^2)."""
    return tuple(Parameter(f"j{a}", d, "kg m^2", f"principal moment of inertia about axis {a}")
                 for a, d in zip(("1", "2", "3"), defaults))


#: The couplings of Euler's equations, derived from the principal moments.
COUPLINGS = (Derived("J23", _J23, "(j2 - j3)/j1"), Derived("J31", _J31, "(j3 - j1)/j2"),
             Derived("J12", _J12, "(j1 - j2)/j3"))


def rigid_body(inertia=None, torque_bound=None) -> Plant:
    """The rigid body with torques on principal axes 1 and 2, as a `Plant`.

    ``inertia=None`` leaves the body free: proofs then treat J23, J31, J12 as
    independent symbols, so a verdict holds for every body. A numeric inertia
    (kg m^2) is validated here and fixes the J's. ``torque_bound`` (N m), if
    given, is the actuator limit |tau1|, |tau2| <= torque_bound (`Input.bound`).

    Examples
    --------
    >>> rigid_body((900, 800, 600)).numeric_values
    (900, 800, 600)
    """
    bound = None if torque_bound is None else float(torque_bound)
    return _plant(None if inertia is None else _checked(inertia), bound)


@cache
def _plant(values, bound=None) -> Plant:
    axes = ("1", "2", "3")
    return Plant(
        name="rigid-body-2",
        description="rigid body, angular velocity in principal axes, torques on principal axes 1 and 2",
        states=tuple(Signal(f"x{a}", "rad/s", f"angular velocity about principal axis {a}") for a in axes),
        inputs=tuple(Input(f"tau{a}", "N m", f"u{a}", "rad/s^2", f"j{a}", f"torque about principal axis {a}",
                           bound=bound) for a in axes[:2]),
        params=inertia_params(DEFAULT_INERTIA),
        derived=COUPLINGS,
        drift=_drift,
        input_fields=_input_fields,
        rules=INERTIA_RULES,
        x0=(0.5, 0.5, 0.5),
        values=values,
        state_quantity="angular velocity",
        input_quantity="torque",
        notes="Euler's equations in principal axes, eq. (2)-(3) of the paper; u_i = tau_i / j_i.",
    )


def _checked(inertia):
    inertia = tuple(inertia)
    if len(inertia) != 3:
        from .errors import InertiaError

        raise InertiaError(f"inertia needs 3 principal moments, got {len(inertia)}")
    return validate_inertia(*inertia)


#: The name user design files know: ``RigidBody((900, 800, 600))`` or ``RigidBody()``.
RigidBody = rigid_body


def rigid_body_time_scale(x, q, tau_max):
    """The time a two-torque detumble needs, estimated from x, the principal moments q (name -> value) and the
    bound (plain arithmetic: SymPy, CasADi or floats). The longer of cancelling x1 and x2 at full torque,
    j_i |x_i| / tau_max, and of moving x3 through J12 x1 x2 with x1 and x2 ramped up and down at full torque over
    T (triangles peaking at tau_max T / (2 j_i), whose product integrates to tau_max^2 T^3 / (12 j1 j2)):
    T3 = (12 j1 j2 |x3| / (|J12| tau_max^2))^(1/3), J12 = (j1 - j2)/j3; at least 1 s. From (0.5, 0.5, 0.5) on
    diag(900, 800, 600): 21.8 s at 50 N m (the minimum time 20.0 s), 4.70 s at 500 N m (4.68 s)."""
    from . import functions as _fn

    j1, j2, j3 = q["j1"], q["j2"], q["j3"]
    t12 = _fn.fmax(j1 * _fn.abs_(x[0]) / tau_max, j2 * _fn.abs_(x[1]) / tau_max)
    j12 = _fn.abs_((j1 - j2) / j3) + 1e-12
    t3 = (12 * j1 * j2 * _fn.abs_(x[2]) / (j12 * tau_max * tau_max) + 1e-12) ** (1.0 / 3.0)
    return _fn.fmax(_fn.fmax(t12, t3), 1.0)

"""A user plant and design in one file: the rigid body with torques on all three axes, detumbled.

Plant: Euler's equations j_i x_i' = (j_k - j_l) x_k x_l + tau_i on every axis. Design: the
detumble law tau = -K omega, with V = omega^T J omega / 2 (the kinetic energy), whose
claimed V-dot = -K |omega|^2 holds for every body through the couplings' definitions
(the gyroscopic terms do no work).

Run it with ``rbsteer verify --design tests/plants/rigid_body_three_torques.py``.
"""

from design import Derived, Design, Gain, Input, Parameter, Plant, Signal
from design.rigid_body import DEFAULT_INERTIA, INERTIA_RULES

AXES = ("1", "2", "3")


def J23(p):
    return (p["j2"] - p["j3"]) / p["j1"]


def J31(p):
    return (p["j3"] - p["j1"]) / p["j2"]


def J12(p):
    return (p["j1"] - p["j2"]) / p["j3"]


def drift(x, p):
    x1, x2, x3 = x
    return (p["J23"] * x2 * x3, p["J31"] * x3 * x1, p["J12"] * x1 * x2)


def input_fields(x, p):
    return ((1, 0, 0), (0, 1, 0), (0, 0, 1))


plant = Plant(
    name="rigid-body-3",
    description="rigid body, angular velocity in principal axes, torques on all three principal axes",
    states=tuple(Signal(f"x{a}", "rad/s", f"angular velocity about principal axis {a}") for a in AXES),
    inputs=tuple(Input(f"tau{a}", "N m", f"u{a}", "rad/s^2", f"j{a}", f"torque about principal axis {a}",
                       bound=50.0) for a in AXES),
    params=tuple(Parameter(f"j{a}", d, "kg m^2", f"principal moment of inertia about axis {a}")
                 for a, d in zip(AXES, DEFAULT_INERTIA)),
    derived=(Derived("J23", J23, "(j2 - j3)/j1"), Derived("J31", J31, "(j3 - j1)/j2"),
             Derived("J12", J12, "(j1 - j2)/j3")),
    drift=drift,
    input_fields=input_fields,
    rules=INERTIA_RULES,
    x0=(0.05, -0.04, 0.03),
    state_quantity="angular velocity",
    input_quantity="torque",
)


def control(x, xi, p):
    """tau_i = -K x_i, commanded as u_i = tau_i / j_i."""
    return tuple(-p["K"] * xk / p[f"j{a}"] for xk, a in zip(x, AXES))


design = Design(
    name="detumble-3",
    description="Rate damping tau = -K omega with three torques (kinetic-energy Lyapunov function)",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("w1", "w2", "w3"),
    errors=lambda x, xi, p: tuple(x),
    V="(j1*w1**2 + j2*w2**2 + j3*w3**2)/2",
    vdot="-K*(w1**2 + w2**2 + w3**2)",
    law_params=("j1", "j2", "j3"),
    gains=(Gain("K", 100.0, doc="rate damping", unit="N m s/rad"),),
    units=(("V", "J"),),
    plant=plant,
    t_final=60.0,
)

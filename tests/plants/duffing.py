"""A user plant that is not a rigid body: a forced Duffing oscillator, stabilised by backstepping.

Plant: m x'' = -k_lin x - k_cub x^3 + F, states x1 = x [m] and x2 = x' [m/s], one input
F = m u [N]. Design: z1 = x1, z2 = x2 + c1 x1 and u = a x1 + b x1^3 - c1 x2 - z1 - c2 z2
(a = k_lin/m, b = k_cub/m), so that z1' = z2 - c1 z1, z2' = -z1 - c2 z2 and
V = (z1^2 + z2^2)/2 has V-dot = -c1 z1^2 - c2 z2^2.

Run it with ``rbsteer verify --design tests/plants/duffing.py``.
"""

from design import Derived, Design, Gain, Input, Parameter, Plant, Signal, positive


def drift(x, p):
    x1, x2 = x
    return (x2, -p["a"] * x1 - p["b"] * x1**3)


def input_fields(x, p):
    return ((0, 1),)


plant = Plant(
    name="duffing",
    description="mass on a hardening spring (Duffing oscillator), force input",
    states=(Signal("x1", "m", "position"), Signal("x2", "m/s", "velocity")),
    inputs=(Input("F", "N", "u", "m/s^2", "m", "force on the mass"),),
    params=(Parameter("m", 2.0, "kg", "mass"),
            Parameter("k_lin", 8.0, "N/m", "linear stiffness"),
            Parameter("k_cub", 4.0, "N/m^3", "cubic stiffness")),
    derived=(Derived("a", lambda p: p["k_lin"] / p["m"], "k_lin/m"),
             Derived("b", lambda p: p["k_cub"] / p["m"], "k_cub/m")),
    drift=drift,
    input_fields=input_fields,
    rules=(positive("m"), positive("k_lin", strict=False), positive("k_cub", strict=False)),
    x0=(1.0, 0.0),
    state_quantity="position and velocity",
    input_quantity="force",
)


def errors(x, xi, p):
    x1, x2 = x
    return (x1, x2 + p["c1"] * x1)


def control(x, xi, p):
    x1, x2 = x
    z1, z2 = errors(x, xi, p)
    return (p["a"] * x1 + p["b"] * x1**3 - p["c1"] * x2 - z1 - p["c2"] * z2,)


design = Design(
    name="duffing-backstepping",
    description="Backstepping to rest for a Duffing oscillator (a plant that is not a rigid body)",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("z1", "z2"),
    errors=errors,
    V="(z1**2 + z2**2)/2",
    vdot="-c1*z1**2 - c2*z2**2",
    law_params=("a", "b"),
    gains=(Gain("c1", 1.0, doc="position error decay rate", unit="1/s"),
           Gain("c2", 2.0, doc="velocity error decay rate", unit="1/s")),
    units=(("z1", "m"), ("z2", "m/s"), ("V", "m^2")),
    plant=plant,
    t_final=20.0,
)

"""A user plant with an angle: a pendulum with a torque at its pivot, brought to rest at the bottom.

Plant: I theta'' = -I w sin(theta) - b theta' + T (I = m l^2, w = g/l), states x1 = theta [rad] (0 at the
bottom) and x2 = theta' [rad/s], one input T = I u [N m]. Law: u = w sin(x1) + (b/I) x2 - k1 x1 - k2 x2: the
gravity and the friction cancelled, x2' = -k1 x1 - k2 x2. V = (k1 x1^2 + x2^2)/2 has
V-dot = -k2 x2^2 (semidefinite), and convergence follows by LaSalle (x2 = 0 for all time makes x1 = 0).
The identity is proved with sin(x1) as a symbol s (and cos(x1) as c, s^2 + c^2 = 1).

Run it with ``rbsteer verify --design tests/plants/pendulum.py``.
"""

from design import Derived, Design, Gain, Input, Parameter, Plant, Signal, positive
from design.functions import sin


def drift(x, p):
    x1, x2 = x
    return (x2, -p["w"] * sin(x1) - p["f"] * x2)


plant = Plant(
    name="pendulum",
    description="pendulum with a torque at its pivot, theta = 0 hanging down",
    states=(Signal("x1", "rad", "angle from the bottom"), Signal("x2", "rad/s", "angular rate")),
    inputs=(Input("T", "N m", "u", "rad/s^2", "I", "torque at the pivot"),),
    params=(Parameter("I", 0.25, "kg m^2", "moment of inertia about the pivot, m l^2"),
            Parameter("w", 19.62, "1/s^2", "g/l"), Parameter("b", 0.05, "N m s", "pivot friction")),
    derived=(Derived("f", lambda p: p["b"] / p["I"], "b/I"),),
    drift=drift,
    input_fields=lambda x, p: ((0, 1),),
    rules=(positive("I"), positive("w"), positive("b", strict=False)),
    x0=(2.5, 0.0),
    state_quantity="angle and rate",
    input_quantity="torque",
)


def control(x, xi, p):
    x1, x2 = x
    return (p["w"] * sin(x1) + p["f"] * x2 - p["k1"] * x1 - p["k2"] * x2,)


design = Design(
    name="pendulum-to-bottom",
    description="A pendulum brought to rest at the bottom, gravity and friction cancelled (a law with an angle)",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("z1", "z2"),
    errors=lambda x, xi, p: (x[0], x[1]),
    V="(k1*z1**2 + z2**2)/2",
    vdot="-k2*z2**2",
    law_params=("w", "f"),
    gains=(Gain("k1", 4.0, doc="angle stiffness", unit="1/s^2"), Gain("k2", 3.0, doc="rate damping", unit="1/s")),
    units=(("z1", "rad"), ("z2", "rad/s"), ("V", "rad^2/s^2")),
    plant=plant,
    t_final=20.0,
)

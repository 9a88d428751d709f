"""A user plant whose law is proved by LaSalle, not Lyapunov alone: a Van der Pol oscillator with a damping law.

Plant: x1' = x2, x2' = -x1 + mu (1 - x1^2) x2 + u, one input F = m u [N]. Law: u = -mu (1 - x1^2) x2 - c x2,
so that with V = (x1^2 + x2^2)/2, V-dot = -c x2^2: only semidefinite. V is radially unbounded, so every
trajectory is bounded, and the largest invariant set in {x2 = 0} is the origin (x2 = 0 for all time makes
x2' = -x1 = 0): `convergence` holds by LaSalle's invariance principle.

Run it with ``rbsteer verify --design tests/plants/van_der_pol.py``.
"""

from design import Design, Gain, Input, Parameter, Plant, Signal, positive


def drift(x, p):
    x1, x2 = x
    return (x2, -x1 + p["mu"] * (1 - x1**2) * x2)


plant = Plant(
    name="van-der-pol",
    description="Van der Pol oscillator, force input",
    states=(Signal("x1", "m", "position"), Signal("x2", "m/s", "velocity")),
    inputs=(Input("F", "N", "u", "m/s^2", "m", "force on the mass"),),
    params=(Parameter("m", 1.0, "kg", "mass"), Parameter("mu", 1.0, "1", "nonlinear damping")),
    drift=drift,
    input_fields=lambda x, p: ((0, 1),),
    rules=(positive("m"), positive("mu", strict=False)),
    x0=(2.0, 0.0),
    state_quantity="position and velocity",
    input_quantity="force",
)


def control(x, xi, p):
    x1, x2 = x
    return (-p["mu"] * (1 - x1**2) * x2 - p["c"] * x2,)


design = Design(
    name="van-der-pol-damping",
    description="Damping of a Van der Pol oscillator: V-dot only semidefinite, convergence by LaSalle",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("z1", "z2"),
    errors=lambda x, xi, p: (x[0], x[1]),
    V="(z1**2 + z2**2)/2",
    vdot="-c*z2**2",
    law_params=("mu",),
    gains=(Gain("c", 1.0, doc="velocity damping", unit="1/s"),),
    units=(("z1", "m"), ("z2", "m/s"), ("V", "m^2")),
    plant=plant,
    t_final=20.0,
)

"""A user plant with a bounded input and a minimum-time NMPC on it: a mass on a linear spring, |F| <= 1 N.

Plant: m x'' = -k x + F, states x1 = x [m] and x2 = x' [m/s], one input F = m u [N] bounded by 1 N
(`Input.bound`: the NMPC's tau_max comes from it). From rest at x1 = 2 m the minimum time to |x| <= 1e-3 is
3.1056 s (`rbsteer mintime --design tests/plants/oscillator.py --radius 1e-3`; pi to exact rest: half a turn
about the centre F/k = 1 m). The design is the real-time iteration of `design.nmpc` on this plant with three
QPs a sample (one leaves the plan stuck holding x1 = F/k near the end: from (2, 0), 7.4 s at rho = 1e4) and
the terminal weight for its scale (rho = 1e5: the plan's end error ~ 1 / (rho |x'|) with |x'| ~ 1).

Run it with ``rbsteer verify --design tests/plants/oscillator.py``.
"""

from design import Gain, Input, Parameter, Plant, Signal, positive
from design.nmpc import Nmpc

plant = Plant(
    name="oscillator",
    description="mass on a linear spring, a bounded force",
    states=(Signal("x1", "m", "position"), Signal("x2", "m/s", "velocity")),
    inputs=(Input("F", "N", "u", "m/s^2", "m", "force on the mass", bound=1.0),),
    params=(Parameter("m", 1.0, "kg", "mass"), Parameter("k", 1.0, "N/m", "stiffness")),
    drift=lambda x, p: (x[1], -p["k"] / p["m"] * x[0]),
    input_fields=lambda x, p: ((0, 1),),
    rules=(positive("m"), positive("k", strict=False)),
    x0=(2.0, 0.0),
    state_quantity="position and velocity",
    input_quantity="force",
)

design = Nmpc(
    name="nmpc-oscillator",
    description="Minimum-time NMPC steering the oscillator to rest under |F| <= 1 N",
    horizon=20, iterations=3, sample=0.1, t_final=20.0, plant=plant,
    gains=(Gain("tau_max", 1.0, doc="the force bound (the plant's Input.bound)", unit="N"),
           Gain("rho", 1e5, doc="weight of the terminal error |x_N|^2/2 against the time", unit="s"),
           Gain("mu", 1e-4, doc="damping added to the QP's Hessian", unit="1"),
           Gain("eps", 1e-6, doc="weight of the input regularisation", unit="s"),
           Gain("t_guess", 20.0, doc="the cold start's guess of the time the steering needs", unit="s")),
)

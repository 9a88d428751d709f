"""A user design that uses `design.functions`: the tanh/sat example of docs/designs.md.

Run it with ``rbsteer harness --design tests/designs/tanh_sat_damper.py``.
"""

from design import Design, Gain
from design.functions import sat, tanh


def errors(x, xi, p):
    return (x[0], x[1])


def control(x, xi, p):
    x1, x2, x3 = x
    return (-p["J23"] * x2 * x3 - p["c"] * tanh(x1), -p["J31"] * x1 * x3 - p["c"] * sat(x2))


design = Design(
    name="tanh-sat-damper",
    description="Cancel the gyroscopic terms on axes 1 and 2; damp x1 through tanh and x2 through sat",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("x1", "x2"),
    errors=errors,
    V="(x1**2 + x2**2)/2",
    vdot="-c*x1*tanh(x1) - c*x2*sat(x2)",
    gains=(Gain("c", 2.0, doc="damping rate", unit="1/s"),),
)

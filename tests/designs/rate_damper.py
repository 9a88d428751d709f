"""A user design, outside the package: damp x1 and x2, leave x3 to the drift.

Run it with ``rbsteer verify --design tests/designs/rate_damper.py``.
"""

from design import Design, Gain


def errors(x, xi, p):
    return (x[0], x[1])


def control(x, xi, p):
    x1, x2, x3 = x
    return (-p["J23"] * x2 * x3 - p["c"] * x1, -p["J31"] * x1 * x3 - p["c"] * x2)


design = Design(
    name="rate-damper",
    description="Cancel the gyroscopic terms on axes 1 and 2 and damp them",
    xi_names=(),
    xi0=(),
    control=control,
    update=lambda x, xi, p: (),
    error_names=("x1", "x2"),
    errors=errors,
    V="(x1**2 + x2**2)/2",
    vdot="-c*x1**2 - c*x2**2",
    gains=(Gain("c", 2.0, doc="damping rate", unit="1/s"),),
)

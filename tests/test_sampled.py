"""`sampled`: the largest dt found for each built-in, and a loop built to fail at every dt."""

import pytest

from design import Design, Gain
from design.checks.sampling import sampled_bounds
from design.ledger import decide
from design.library import builtin

# Orientation from the issue (x0 = (0.5, 0.5, 0.5), 200 s): paper-known converges up to ~0.196 s,
# smooth-steering up to ~1.80 s. Ours: three starts, each design's t_final, a 3 % bisection.
EXPECTED = {"paper-known": (0.10, 0.25), "paper-adaptive": (0.08, 0.26), "smooth-steering": (0.8, 2.0)}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_builtin_dt_bounds_are_numerical_and_in_the_ledger(name):
    d = builtin(name)
    r = sampled_bounds(d)
    lo, hi = EXPECTED[name]
    assert lo < r.dt_decrease <= r.dt_converge < hi
    claim = decide("sampled", d)
    assert claim.verdict == "holds" and claim.kind == "numerical"
    assert "dt_V =" in claim.figure and "RK4 substeps" in claim.evidence and "bisected to 3%" in claim.evidence


def test_an_unstable_loop_fails_at_every_dt():
    def control(x, xi, p):
        x1, x2, x3 = x
        return (-p["J23"] * x2 * x3 + p["c"] * x1, -p["J31"] * x1 * x3 - p["c"] * x2)

    d = Design(name="anti-damper", description="pushes x1 away", xi_names=(), xi0=(), control=control,
               update=lambda x, xi, p: (), error_names=("x1", "x2"), errors=lambda x, xi, p: (x[0], x[1]),
               V="(x1**2 + x2**2)/2", vdot="c*x1**2 - c*x2**2", gains=(Gain("c", 2.0),), t_final=2.0)
    r = sampled_bounds(d)  # searched for V decrease although its claimed V-dot is not <= 0
    assert r.dt_decrease == 0 and r.dt_converge == 0
    claim = decide("sampled", d)
    assert claim.verdict == "fails" and claim.kind == "numerical" and "dt_conv = 0 s" in claim.figure

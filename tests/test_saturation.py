"""`saturation-region`: c* certified for smooth-steering, refused where V is not definite, failed at c* = 0."""

import dataclasses

import numpy as np
import pytest
import sympy as sp

from design import rigid_body
from design.checks.intervals import certify, enclosure
from design.ledger import decide
from design.library import builtin
from design.symbolic import closed_loop

BODY = (900.0, 800.0, 600.0)


def _region(design):
    return decide("saturation-region", design)


@pytest.mark.parametrize("tau_max", [50.0, 500.0])
def test_smooth_steering_c_star_is_certified_at_the_plants_bound(tau_max):
    d = builtin("smooth-steering", rigid_body(BODY, torque_bound=tau_max))
    claim = _region(d)
    assert claim.verdict == "holds" and claim.kind == "certified", claim.evidence
    assert f"<= {tau_max:g} N m" in claim.evidence and "c* >=" in claim.figure
    if tau_max == 50.0:
        # along the e1 axis tau1 = -j1 c1 e1 reaches 50 N m at e1 = 50/900: c* <= (50/900)^2 / 2
        assert "0.00154321]" in claim.evidence


def test_the_free_body_reports_c_star_at_the_reference_levels():
    claim = _region(builtin("smooth-steering"))
    assert claim.verdict == "holds"
    assert "reference levels 50, 500 N m" in claim.evidence and claim.figure.count("c* >=") == 2


@pytest.mark.parametrize("name", ["paper-known", "paper-adaptive"])
def test_the_papers_v_gives_no_region_and_the_verdict_says_why(name):
    claim = _region(builtin(name))
    assert claim.verdict == "fails" and "not positive definite" in claim.evidence
    assert "V -> 0 while |tau" in claim.evidence and "c* = 0" in claim.figure


def test_a_law_whose_torque_at_rest_exceeds_the_bound_fails():
    d = builtin("smooth-steering", rigid_body(BODY, torque_bound=50.0))
    control = d.control
    offset = dataclasses.replace(d, name="offset", control=lambda x, xi, p: (control(x, xi, p)[0] + 0.1,
                                                                               control(x, xi, p)[1]))
    claim = _region(offset)  # tau1 = 900 * 0.1 = 90 N m at x = 0
    assert claim.verdict == "fails" and "already exceeds the bound" in claim.evidence


def test_interval_enclosure_contains_the_range_and_certify_refutes_a_false_bound():
    x, y = sp.symbols("x y", real=True)
    f = x**3 - 2 * x * y + sp.tanh(y) / (1 + x**2)
    rng = np.random.default_rng(3)
    lo = rng.uniform(-2, 0, (50, 2))
    hi = lo + rng.uniform(0, 2, (50, 2))
    f_lo, f_hi = enclosure(f, (x, y), lo, hi)
    g = sp.lambdify((x, y), f, "numpy")
    for _ in range(20):
        p = lo + rng.uniform(0, 1, lo.shape) * (hi - lo)
        v = g(p[:, 0], p[:, 1])
        assert np.all(f_lo <= v) and np.all(v <= f_hi)
    # |x + y| <= 1.5 holds on the unit disc only up to sqrt(2): proved at 1.5, refuted at 1.3
    disc = x**2 + y**2
    assert certify(disc, 1.0, [(x + y, -1.5, 1.5)], (x, y), np.array([-1.0, -1.0]), np.array([1.0, 1.0])).proved
    bad = certify(disc, 1.0, [(x + y, -1.3, 1.3)], (x, y), np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert not bad.proved and bad.witness is not None and abs(bad.witness.sum()) > 1.3


def test_closed_loop_of_a_bounded_plant_keeps_the_bounds():
    cl = closed_loop(builtin("smooth-steering", rigid_body(BODY, torque_bound=50.0)))
    assert cl.design.plant.bounds == (50.0, 50.0)

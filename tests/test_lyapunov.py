"""V-dot identities, definiteness, error maps: on the built-ins and on designs built to fail."""

import dataclasses

import pytest
import sympy as sp

from design.checks.definite import classify
from design.checks.lyapunov import error_map, identity, positivity, rational_identity, vdot_class
from design.ledger import design_claims
from design.library import builtin
from design.symbolic import closed_loop

a, b, c = sp.symbols("a b c", real=True)
k = sp.Symbol("k", positive=True)


def test_every_builtin_vdot_is_an_identity(any_design):
    res = identity(closed_loop(any_design))
    assert res.holds and res.residual == 0


@pytest.mark.parametrize("name, index", [("paper-known", 0), ("paper-known", 1), ("paper-adaptive", 2),
                                         ("paper-adaptive", 4)])
def test_flipped_update_sign_fails_with_a_nonzero_residual(flipped, name, index):
    bad = flipped(builtin(name), index)
    res = identity(closed_loop(bad))
    assert not res.holds
    assert sp.expand(res.residual) != 0
    (vdot,) = [cl for cl in design_claims(bad) if cl.id == "vdot"]
    assert vdot.verdict == "fails" and "residual" in vdot.evidence


def test_smooth_steering_identity_needs_j12_nonzero():
    res = identity(closed_loop(builtin("smooth-steering")))
    assert res.holds and [str(x) for x in res.conditions] == ["J12"]


def test_wrong_claimed_vdot_fails():
    d = builtin("smooth-steering")
    bad = dataclasses.replace(d, vdot="-k*x3**4 - c1*e1**2 - 2*c2*e2**2", name="wrong-claim")
    res = identity(closed_loop(bad))
    assert not res.holds


def test_rational_identity_reports_denominators():
    res = rational_identity(a / b + 1, (a + b) / b)
    assert res.holds and res.conditions == [b]
    assert not rational_identity(a**2, a).holds


@pytest.mark.parametrize("expr, want, sign, missing", [
    (a**2 + 3 * b**4, +1, 1, ()),
    (a**2 + b**2 - a * b, +1, 1, ()),  # quadratic form, Sylvester
    (a**2 - b**2, +1, None, ()),
    (a**2 + 2 * a * b + b**2, +1, None, ()),  # semidefinite quadratic form
    (-k * a**2, -1, -1, ("b",)),
    (a**2 + 1, +1, None, ()),
    (a**3, +1, None, ()),
])
def test_classify(expr, want, sign, missing):
    res = classify(expr, (a, b), want)
    assert res.sign == sign
    if sign is not None:
        assert tuple(str(v) for v in res.missing) == missing


def test_classify_turns_unknown_signs_into_conditions():
    res = classify(c * a**2 + b**2, (a, b), +1)
    assert res.sign == 1 and res.conditions == ["c > 0"]


def test_paper_known_v_is_definite_only_in_error_coordinates():
    cl = closed_loop(builtin("paper-known"))
    pos, em = positivity(cl)
    assert pos.definite and pos.radially_unbounded
    assert not em.global_diffeo
    (zero,) = em.zero_set
    x1, x2, x3 = cl.s.x
    eta, tt = cl.s.xi
    assert zero == {x1: 0, x2: 0, tt: 0, x3: -eta}


def test_smooth_steering_error_map_is_a_global_diffeomorphism():
    cl = closed_loop(builtin("smooth-steering"))
    em = error_map(cl)
    assert em.global_diffeo
    cls = vdot_class(cl)
    assert cls.definite


def test_adaptive_vdot_misses_the_parameter_errors():
    cls = vdot_class(closed_loop(builtin("paper-adaptive")))
    assert cls.sign == -1
    assert [v.name for v in cls.missing] == ["J23_tilde", "J31_tilde", "J12_tilde"]

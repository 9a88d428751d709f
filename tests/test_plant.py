"""The plant: inertia validation, couplings, and the dynamics on every backend."""

import math

import pytest

from design import InertiaError, RigidBody
from design.rigid_body import coupling, dynamics, torques, validate_inertia


def test_default_body_couplings():
    J23, J31, J12 = coupling(900.0, 800.0, 600.0)
    assert J23 == pytest.approx(200 / 900)
    assert J31 == pytest.approx(-300 / 800)
    assert J12 == pytest.approx(100 / 600)


@pytest.mark.parametrize("inertia, match", [
    ((0, 1, 1), r"j1 = 0 kg m\^2 must be > 0"),
    ((1, -2, 2), r"j2 = -2 kg m\^2 must be > 0"),
    ((1, 1, math.nan), r"j3 = nan is not finite"),
    ((1, 1, 3), r"triangle inequality j1 \+ j2 >= j3"),
    ((5, 1, 1), r"triangle inequality j2 \+ j3 >= j1"),
    ((1, 5, 1), r"triangle inequality j3 \+ j1 >= j2"),
    (("a", 1, 1), r"j1 = 'a' is not a real number"),
])
def test_unphysical_inertia_is_refused_with_the_condition_named(inertia, match):
    with pytest.raises(InertiaError, match=match):
        RigidBody(inertia)


def test_symmetric_body_is_legal():
    body = RigidBody((900, 900, 600))
    assert coupling(*body.values)[2] == 0


def test_flat_plate_limit_is_legal():
    assert validate_inertia(1, 1, 2) == (1, 1, 2)


def test_dynamics_and_torques_by_hand():
    x, u, J = (1.0, 2.0, 3.0), (0.5, -0.5), (0.1, 0.2, 0.3)
    assert dynamics(x, u, J) == pytest.approx((0.1 * 6 + 0.5, 0.2 * 3 - 0.5, 0.3 * 2))
    assert torques(u, (900, 800, 600)) == (450.0, -400.0)


def test_a_rule_is_one_definition_for_python_c_and_text():
    from design.rules import Rule

    r = Rule(("j1", "j2"), ">=", ("j3",), "the triangle inequality")
    assert r.text() == "j1 + j2 >= j3"
    assert r.c_condition({"j1": 0, "j2": 1, "j3": 2}) == "v[0] + v[1] >= v[2]"
    assert r.holds({"j1": 1.0, "j2": 2.0, "j3": 3.0}) and not r.holds({"j1": 1.0, "j2": 1.0, "j3": 3.0})
    assert not r.holds({"j1": math.nan, "j2": 1.0, "j3": 1.0})  # NaN breaks every rule, as in C


def _plant(**over):
    from design import Input, Parameter, Plant, Signal, positive

    kw = dict(name="p", description="d", states=(Signal("y", "m"),), inputs=(Input("F", "N", "u", "m/s^2", "m"),),
              params=(Parameter("m", 1.0, "kg"),), drift=lambda x, p: (0,), input_fields=lambda x, p: ((1,),),
              rules=(positive("m"),))
    kw.update(over)
    return Plant(**kw)


@pytest.mark.parametrize("over, match", [
    (dict(inputs=()), "needs at least one input"),
    (dict(drift=lambda x, p: (0, 0)), "drift has 2 components for 1 states"),
    (dict(input_fields=lambda x, p: ((1,), (1,))), "input_fields must give 1 columns"),
    (dict(drift=lambda x, p: (p["q"],)), "unknown parameter 'q'"),
    (dict(params=(__import__("design").Parameter("m", -1.0, "kg"),)), "default parameters are invalid"),
    (dict(values=(0.0,)), r"m = 0.0 kg must be > 0"),
    (dict(states=(__import__("design").Signal("m", "m"),)), "names used twice: m"),
])
def test_a_malformed_plant_is_refused_with_the_problem_named(over, match):
    from design import DesignError

    with pytest.raises(DesignError, match=match):
        _plant(**over)


def test_the_rigid_body_is_one_plant_value():
    body = RigidBody()
    assert (body.nx, body.nu, body.param_names, body.derived_names) == (3, 2, ("j1", "j2", "j3"),
                                                                         ("J23", "J31", "J12"))
    assert body == RigidBody() and body.is_symbolic
    p = body.evaluate((900.0, 800.0, 600.0))
    assert body.dynamics((1.0, 2.0, 3.0), (0.5, -0.5), p) == pytest.approx(
        dynamics((1.0, 2.0, 3.0), (0.5, -0.5), coupling(900.0, 800.0, 600.0)))
    assert body.physical((0.5, -0.5), p) == torques((0.5, -0.5), (900.0, 800.0, 600.0))
    assert body.normalised(body.physical((0.5, -0.5), p), p) == pytest.approx((0.5, -0.5))


def test_a_rule_refuses_a_string_for_a_tuple():
    from design.rules import Rule

    with pytest.raises(ValueError, match="tuples of parameter names"):
        Rule("mk", ">")


def test_comment_text_cannot_close_a_c_comment():
    from codegen.context import comment_safe

    assert "*/" not in comment_safe("a label */ + 1) { return 1; } if (0 /*")


def test_the_plants_rk4_is_built_once_for_equal_plants():
    """A plant is a value: equal plants share one RK4 Function (the closed loops of a claim do not rebuild it),
    and its answers are those of a fresh build."""
    import numpy as np

    from design.integrate import _build, plant_rk4
    from design.rigid_body import rigid_body

    a, b = rigid_body(), rigid_body()
    assert a == b and plant_rk4(a, 20) is plant_rk4(b, 20) and plant_rk4(a, 20) is not plant_rk4(a, 10)
    args = ([0.5, -0.2, 0.3], [10.0, -5.0], list(a.numeric_values), 0.2)
    assert np.array_equal(plant_rk4(a, 20)(*args).full(), _build(a, 20, "plant_rk4")(*args).full())

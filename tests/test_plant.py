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

"""Lie brackets, LARC and Sussmann's bad brackets on cases with known answers."""

import sympy as sp

from design import RigidBody
from design.checks.lie import bad_brackets, bracket_search, larc, lie_bracket
from design.plantcheck import generators as plant_generators
from design.plantcheck import plant_larc, plant_symbols

x = sp.symbols("x1 x2 x3", real=True)
J = sp.symbols("J23 J31 J12", real=True)


def generators(x, J):
    """The free rigid body's fields with couplings J (symbols or numbers)."""
    body = RigidBody()
    xs, p = plant_symbols(body)
    gen = plant_generators(body, xs, dict(p, J23=J[0], J31=J[1], J12=J[2]))
    return {k: v.xreplace(dict(zip(xs, x))) for k, v in gen.items()}


def test_bracket_convention_on_a_hand_computed_pair():
    # f = (x2, 0, 0), g = (0, 0, x1): (dg/dx) f - (df/dx) g = (0, 0, x2) - (0, 0, 0)
    f = sp.Matrix([x[1], 0, 0])
    g = sp.Matrix([0, 0, x[0]])
    assert lie_bracket(f, g, x) == sp.Matrix([0, 0, x[1]])
    assert lie_bracket(g, f, x) == -sp.Matrix([0, 0, x[1]])


def test_brackets_satisfy_the_jacobi_identity():
    gen = generators(x, J)
    f, g1, g2 = gen["f"], gen["g1"], gen["g2"]
    h = sp.Matrix([x[2] ** 2, x[0], 0])
    jac = (lie_bracket(f, lie_bracket(g1, h, x), x) + lie_bracket(g1, lie_bracket(h, f, x), x)
           + lie_bracket(h, lie_bracket(f, g1, x), x)).applyfunc(sp.expand)
    assert jac.is_zero_matrix
    assert lie_bracket(g1, g2, x).is_zero_matrix


def test_free_body_larc_needs_j1_ne_j2_and_a_depth_three_bracket():
    res = plant_larc(RigidBody())
    assert res.holds is None and res.condition == [J[2]]
    assert res.spanning == ["g1", "g2", "[g1, [f, g2]]"]
    assert res.determinant == -J[2]
    (degenerate,) = res.degenerate.values()
    assert degenerate.holds is False


def test_depth_two_is_not_enough_on_the_x3_axis():
    res = larc(generators(x, J), x, depth=2)
    assert res.holds is False
    assert "x1 = 0" in res.drop_set and "x2 = 0" in res.drop_set


def test_symmetric_body_fails_larc_everywhere():
    body = RigidBody((900, 900, 600))
    res = plant_larc(body)
    assert res.holds is False
    xs, p = plant_symbols(body)
    assert p["J12"] == 0


def test_asymmetric_numeric_body_holds():
    res = plant_larc(RigidBody((900, 800, 600)))
    assert res.holds is True
    assert res.determinant == -sp.Rational(1, 6)


def test_bad_brackets_to_depth_three():
    bad = bad_brackets(generators(x, J), x, 3)
    labels = [b.label for b, _ in bad]
    assert labels == ["f", "[g1, [f, g1]]", "[g2, [f, g2]]"]
    assert all(vanishes for _, vanishes in bad)
    # A drift with a constant term: f itself is bad and does not vanish at 0.
    shifted = {"f": sp.Matrix([0, 0, 1]), "g1": sp.Matrix([1, 0, 0]), "g2": sp.Matrix([0, 1, 0])}
    ((b, vanishes),) = bad_brackets(shifted, x, 1)
    assert b.label == "f" and b.vector == sp.Matrix([0, 0, 1]) and vanishes is False


def test_search_degrees_count_generators():
    found = bracket_search(generators(x, J), x, 3)
    by_label = {b.label: b for b in found}
    assert by_label["[g1, [f, g2]]"].degree == (1, 1, 1)
    assert by_label["[g1, [f, g2]]"].vector == sp.Matrix([0, 0, -J[2]])

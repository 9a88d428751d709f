"""Equilibria, LaSalle sets and the exact x3 limit, checked against hand results and a simulation."""

from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from design.checks.equilibria import equilibria, invariant_subset, solve_set
from design.checks.limits import linear_error_dynamics, lyapunov_equation, state_limits
from design.library import builtin
from design.rigid_body import coupling
from design.spec import Params
from design.symbolic import closed_loop


def test_known_equilibria_are_a_line():
    cl = closed_loop(builtin("paper-known"))
    x1, x2, x3 = cl.s.x
    eta, tt = cl.s.xi
    (branch,) = equilibria(cl)
    assert branch == {x1: 0, x2: 0, tt: 0, eta: -x3}


def test_smooth_steering_has_only_the_origin():
    cl = closed_loop(builtin("smooth-steering"))
    assert equilibria(cl) == [dict(zip(cl.s.x, (0, 0, 0)))]


def test_solve_set_drops_sub_branches_and_complex_ones():
    a, b = sp.symbols("a b", real=True)
    # a*b = 0 and a*(a - 1) = 0: branches {a = 0} (b free) and {a = 1, b = 0}
    got = solve_set([a * b, a * (a - 1)], [a, b])
    assert {a: 0} in got and {a: 1, b: 0} in got and len(got) == 2
    assert solve_set([a**2 + 1], [a]) == []


def test_lasalle_iteration_shrinks_a_non_invariant_set():
    # smooth-steering on {x3 = 0}: x3' = J12 x1 x2 is not 0 there, so the set is not invariant and
    # x1 x2 = 0 is added. {x3 = x1 = 0}: x1' = 0, x3' = 0 (x2 moves freely inside). {x3 = x2 = 0}:
    # x2' = -c2 e2 - J12 x1 x3 = 0 and x3' = 0 (x1 moves freely inside). Both are invariant.
    cl = closed_loop(builtin("smooth-steering"))
    x1, x2, x3 = cl.s.x
    inv = invariant_subset(cl, [x3])
    assert sorted(inv.branches, key=str) == sorted([{x1: 0, x3: 0}, {x2: 0, x3: 0}], key=str)
    assert inv.iterations >= 2
    # {x1 = x3 = 0} is itself invariant: nothing to remove.
    assert invariant_subset(cl, [x3, x1]).iterations == 1


def test_lyapunov_equation_scalar_and_matrix():
    A = sp.Matrix([[-2]])
    assert lyapunov_equation(A, sp.Matrix([[1]])) == sp.Matrix([[sp.Rational(1, 4)]])
    A = sp.Matrix([[0, 1], [-1, -1]])
    P = lyapunov_equation(A, sp.eye(2))
    assert (A.T * P + P * A + sp.eye(2)).is_zero_matrix


def test_known_x3_limit_closed_form():
    cl = closed_loop(builtin("paper-known"))
    led = linear_error_dynamics(cl)
    assert led is not None and led.hurwitz
    (lim,) = state_limits(cl, led)
    x1, x2, x3 = cl.s.x
    J12 = cl.s.params["J12"]
    assert sp.expand(lim.limit - (x3 - J12 * x1**2 / 2)) == 0


def test_known_x3_limit_matches_a_cvodes_simulation():
    """Independent check of the Lyapunov-equation limit: integrate the closed loop with CVODES."""
    d = builtin("paper-known")
    inertia = (900.0, 800.0, 600.0)
    J = coupling(*inertia)
    p = Params(dict(zip(("J23", "J31", "J12"), J)))
    X = ca.SX.sym("s", 5)
    x, xi = [X[i] for i in range(3)], [X[3], X[4]]
    u = d.control(x, xi, p)
    xdot = (J[0] * x[1] * x[2] + u[0], J[1] * x[2] * x[0] + u[1], J[2] * x[0] * x[1])
    rhs = ca.vertcat(*xdot, *d.update(x, xi, p))
    F = ca.integrator("F", "cvodes", {"x": X, "ode": rhs}, 0.0, 60.0, {"abstol": 1e-12, "reltol": 1e-12})
    end = np.array(F(x0=[0.5, 0.5, 0.5, 0.0, 0.0])["xf"]).ravel()
    assert abs(end[2] - 23 / 48) < 1e-8
    assert abs(end[0]) < 1e-8 and abs(end[1]) < 1e-8
    assert abs(end[3] + 23 / 48) < 1e-8  # eta -> -x3(inf): theta_hat does not tend to theta_ss


def test_holdable_set_on_the_rigid_body_and_on_a_fully_actuated_one():
    from design.checks.setpoints import holdable_set
    from design.plantcheck import generators, plant_symbols
    from design.rigid_body import rigid_body

    body = rigid_body()
    x, p = plant_symbols(body)
    J = sp.symbols("J23 J31 J12", real=True)
    gen = generators(body, x, p)
    hold = holdable_set(gen["f"], [gen["g1"], gen["g2"]], x)
    assert hold.conditions == [J[2] * x[0] * x[1]]
    full = holdable_set(gen["f"], [gen["g1"], gen["g2"], sp.Matrix([0, 0, 1])], x)
    assert full.conditions == []  # three torques: every x is holdable


def test_limits_refuse_designs_built_to_fail(flipped):
    # theta_tilde' with its sign flipped: still linear, but A is no longer Hurwitz.
    led = linear_error_dynamics(closed_loop(flipped(builtin("paper-known"), 1)))
    assert led is not None and not led.hurwitz
    # eta' flipped: J12 x1 x2 no longer cancels, the error dynamics are not linear.
    assert linear_error_dynamics(closed_loop(flipped(builtin("paper-known"), 0))) is None
    # A non-Hurwitz A has no Lyapunov solution P > 0 to hand out: the ledger gives no limit.
    from design.ledger import design_claims

    (conv,) = [c for c in design_claims(flipped(builtin("paper-known"), 1)) if c.id == "convergence"]
    assert "Exact limits" not in conv.evidence


def test_l2_boundedness_holds_for_the_paper_and_a_user_damper():
    from design.checks.boundedness import l2_boundedness
    from design.loader import load_design

    for name in ("paper-known", "paper-adaptive"):
        b = l2_boundedness(closed_loop(builtin(name)))
        assert b.holds is True and [str(w) for w in b.free] == ["x3"]
    damper = load_design(str(Path(__file__).parent / "designs" / "rate_damper.py"))
    b = l2_boundedness(closed_loop(damper))
    assert b.holds is True  # x3' = J12 x1 x2 with x1, x2 in L2


def test_l2_boundedness_fails_on_designs_built_to_fail_it(flipped):
    import dataclasses

    from design.checks.boundedness import l2_boundedness
    from design.loader import load_design

    assert l2_boundedness(closed_loop(flipped(builtin("paper-known"), 1))).holds is None  # V-dot not an identity
    assert l2_boundedness(closed_loop(builtin("smooth-steering"))).holds is None  # -k x3^4 is not a square
    damper = load_design(str(Path(__file__).parent / "designs" / "rate_damper.py"))
    # Damp x1 only: V-dot = -c x1^2, so only x1 is in L2 and x3' = J12 x1 x2 has one L2 factor.
    one = dataclasses.replace(
        damper, name="x1-only",
        control=lambda x, xi, p: (-p["J23"] * x[1] * x[2] - p["c"] * x[0], -p["J31"] * x[0] * x[2]),
        vdot="-c*x1**2")
    b = l2_boundedness(closed_loop(one))
    assert b.holds is None and "not a sum of products of two L2 signals" in b.reason

"""fast-steering: its claims, its backends agreeing, and its closed loop at the torque limit."""

import math

import numpy as np
import pytest

from design.checks.lyapunov import identity
from design.library import builtin, fast_steering
from design.symbolic import closed_loop
from design.verify import verify
from rbsteer.cli import main
from rbsteer.robustness import CASES, format_table, robustness
from rbsteer.simulate import make_setup, simulate, with_true_plant

#: `rbsteer mintime --radius 1e-3`: the minimum time to |x| <= 1e-3 from (0.5, 0.5, 0.5) at 50 N m
T_MIN_1E3 = 20.010


def test_vdot_identity_is_exact_and_holds_if_j1_differs_from_j2():
    d = builtin("fast-steering")
    ident = identity(closed_loop(d))
    assert ident.holds and ident.residual == 0
    by_id = {c.id: c for c in verify([d]) if c.design == "fast-steering"}
    assert by_id["vdot"].verdict == "holds-if" and "J12" in by_id["vdot"].condition
    # v-positive, convergence: argued in the docstring, see designs.md; dt-rule: tests/test_dt_rules.py
    assert set(by_id) == {"vdot", "larc", "dt-rule"}


def test_root_is_exact_for_sympy_and_a_float_power_otherwise():
    import sympy as sp

    w = sp.Symbol("w", positive=True)
    assert fast_steering.root(w, 6) == w ** sp.Rational(1, 6)
    assert fast_steering.root(64.0, 6) == pytest.approx(2.0)


def test_targets_derivatives_match_finite_differences():
    p = {"a": 0.6, "b": 0.2, "c": 0.2, "eps": 1e-3, "J12": 1 / 6}
    for x3 in (-0.4, -1e-3, 2e-4, 0.3):
        h = 1e-7 * max(1.0, abs(x3))
        a_p, b_p, _, _ = fast_steering.targets(x3 + h, p)
        a_m, b_m, _, _ = fast_steering.targets(x3 - h, p)
        _, _, da, db = fast_steering.targets(x3, p)
        assert da == pytest.approx((a_p - a_m) / (2 * h), rel=1e-5, abs=1e-6)
        assert db == pytest.approx((b_p - b_m) / (2 * h), rel=1e-5, abs=1e-6)


def test_reaches_the_ball_within_1_5_times_the_minimum_time_at_50_N_m():
    setup = with_true_plant(make_setup(builtin("fast-steering"), t_final=40.0, mode="sampled", dt=1e-3),
                            tau_max=50.0)
    tr = simulate(setup)
    assert np.max(np.abs(tr.tau)) <= 50.0 + 1e-12
    assert tr.settled_at is not None and tr.settled_at < 1.5 * T_MIN_1E3
    assert math.isclose(tr.settled_at, 23.27, abs_tol=0.1)  # docs/performance.md


def test_robustness_rows_and_table():
    cases = CASES()
    assert len(cases) == 11 and cases[1].scale == (1.1, 1.1, 1.1)
    rows = robustness(builtin("fast-steering"), 50.0, t_final=2.0, dt=5e-3, tol=2.0, cases=cases[:2] + cases[-1:])
    assert [r.case for r in rows] == ["exact", "10% heavier", "noise 0.001"]
    assert all(r.settled_at == 0.0 for r in rows)  # |x0| = 0.87 < 2
    rows = robustness(builtin("fast-steering"), 50.0, t_final=1.0, dt=5e-3, tol=1e-3, cases=cases[:1])
    assert rows[0].settled_at is None
    assert "not in 1 s" in format_table(rows * 1 + [r.__class__(r.design, r.tau_max, c.name, None, 1.0)
                                                    for r in rows for c in cases[1:]], 1.0)


def test_robustness_cli(capsys):
    assert main(["robustness", "--design", "fast-steering", "--tau-max", "50", "--t-final", "0.5",
                 "--dt", "0.005"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| design | bound |") and "| fast-steering | 50 N m |" in out
    # 10 ms is the edge of fast-steering's sampling rule (0.01 s at the defaults): refused in one line
    assert main(["robustness", "--design", "fast-steering", "--tau-max", "50", "--t-final", "0.5",
                 "--dt", "0.01"]) == 2
    assert "dt < 2 eps^(1/3) / c" in capsys.readouterr().err

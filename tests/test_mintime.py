"""`rbsteer mintime`: the minimum time under a torque bound, on cases with a known answer, the anchor, and the
solutions of the nine-guess solver it replaced."""

import json

import pytest

from design.errors import ParameterError, RbsteerError
from design.rigid_body import rigid_body
from rbsteer import mintime
from rbsteer.cli import main
from rbsteer.mintime import MinTimeSolver, min_time, switching_times

#: j2 = j3 makes J23 = 0, so x1' = tau1 / j1 exactly: from (a, 0, 0) the minimum time is j1 |a| / T.
SYMMETRIC = (900.0, 600.0, 600.0)


@pytest.mark.parametrize("a, radius", [(0.1, 0.0), (-0.2, 0.0), (0.1, 0.04)])
def test_single_axis_spin_down_is_exact(a, radius):
    r = min_time(rigid_body(SYMMETRIC), (a, 0.0, 0.0), 50.0, radius=radius, intervals=10)
    assert r.t_min == pytest.approx(900.0 * (abs(a) - radius) / 50.0, rel=1e-5)  # IPOPT's tolerance
    assert r.end_error < 1e-6  # the ball constraint is on |x|^2, met to IPOPT's tolerance
    assert r.switches == ()
    assert r.tau[:, 0] == pytest.approx([-50.0 if a > 0 else 50.0] * 10, abs=1e-5)


def test_anchor_to_the_origin_at_50_N_m():
    """The issue's anchor, 20.026 s, from the first initial guess only (the full run tries nine)."""
    r = min_time(rigid_body(), (0.5, 0.5, 0.5), 50.0, intervals=200, max_guesses=1)
    assert r.t_min == pytest.approx(20.026, abs=1e-3)
    assert r.end_error < 1e-6
    assert len(r.switches) == 3


def test_switch_inside_an_interval_is_placed_by_impulse():
    import numpy as np

    t = np.linspace(0, 4, 5)
    tau = np.array([[1.0], [1.0], [0.5], [-1.0]])  # +1 for 0.75 of interval 2, then -1
    assert switching_times(t, tau, ("u",), 1.0)["u"] == [pytest.approx(2.75)]


def test_cli_json_keys(capsys):
    assert main(["mintime", "--inertia", "900,600,600", "--x0", "0.1,0,0", "--intervals", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"t_min", "switches", "end_error"}
    assert out["t_min"] == pytest.approx(1.8, rel=1e-6)


def test_cli_text_and_plot(tmp_path, capsys):
    plot = tmp_path / "m.png"
    # j1 = j3 makes J31 = 0: x2' = tau2 / j2, so the time is j2 |x2| / T = 900 * 0.1 / 50 = 1.8 s
    assert main(["mintime", "--inertia", "600,900,600", "--x0", "0,-0.1,0", "--intervals", "10",
                 "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "minimum time to the origin" in out and "1.800000 s" in out and "never" in out
    assert plot.stat().st_size > 0


@pytest.mark.parametrize("kw, match", [
    (dict(tau_max=0.0), "--tau-max must be > 0"),
    (dict(tau_max=50.0, radius=-1.0), "--radius must be >= 0"),
    (dict(tau_max=50.0, radius=1.0), "already within"),
])
def test_bad_input(kw, match):
    with pytest.raises(RbsteerError, match=match):
        min_time(rigid_body(), (0.5, 0.5, 0.5), intervals=10, **kw)


#: The answers of the solver before the coarse-to-fine one (nine IPOPT solves at 200 intervals through
#: CasADi Opti, 17-24 s each), from `rbsteer mintime --inertia J --x0 X --tau-max T --radius R --json`
#: at commit a9dd1c2: (J, X, T, R) -> (t_min, switches).
OLD = [
    ((900, 800, 600), (0.5, 0.5, 0.5), 50.0, 1e-3, 20.010005, (4.0019, 7.1682, 19.6995)),  # the reference
    ((900, 800, 600), (0.5, 0.5, 0.5), 50.0, 0.0, 20.026526, (4.0006, 7.1669, 19.7057)),  # a minimum at 31.68 too
    ((900, 800, 600), (0.5, 0.5, 0.5), 500.0, 1e-3, 4.681386, (1.9985, 2.3521)),
    ((1000, 700, 650), (0.3, -0.4, 0.6), 50.0, 1e-3, 12.070252, (0.2831, 3.5782)),
    ((850, 880, 620), (0.5, 0.5, 0.5), 50.0, 1e-3, 38.355816, (14.1573, 18.0498, 27.0015)),  # j1 < j2
    ((950, 760, 560), (-0.2, 0.1, 0.4), 100.0, 0.0, 8.727492, (2.9741, 4.0254)),
    # two minima 1% apart; coarse solves on 20 intervals saw only the other one (4.5837 s)
    ((844.3, 783.2, 624.3), (0.2, -0.286, -0.275), 500.0, 1e-3, 4.539636, (2.1542, 2.3749)),
]


@pytest.mark.parametrize("inertia, x0, tau_max, radius, t_old, switches_old", OLD)
def test_the_same_minimum_as_the_nine_guess_solver(inertia, x0, tau_max, radius, t_old, switches_old):
    r = min_time(rigid_body(inertia), x0, tau_max, radius=radius, intervals=200)
    assert r.t_min == pytest.approx(t_old, abs=1e-4)  # the issue asks for 1e-3 s; they agree to 1e-9
    assert r.switches == pytest.approx(switches_old, abs=1e-3)
    assert r.end_error < (1e-5 if radius else 1e-7)


def test_one_solver_for_many_bodies_gives_the_one_shot_answer():
    """A campaign's solver: one NLP for every body, x0 and bound (the body and x0 are its parameters)."""
    solver = MinTimeSolver(rigid_body(), intervals=200, radius=1e-3)
    first = solver.solve((0.5, 0.5, 0.5), 500.0, values=(900, 800, 600))
    built = mintime._nlp.cache_info().misses
    inertia, x0, tau_max, _, t_old, _ = OLD[4]
    r = solver.solve(x0, tau_max, values=inertia)
    assert mintime._nlp.cache_info().misses == built  # nothing rebuilt for another body and bound
    assert first.t_min == pytest.approx(OLD[2][4], abs=1e-4) and r.t_min == pytest.approx(t_old, abs=1e-4)
    one_shot = min_time(rigid_body(inertia), x0, tau_max, radius=1e-3, intervals=200)
    assert r.t_min == pytest.approx(one_shot.t_min, abs=1e-9)
    assert r.tau == pytest.approx(one_shot.tau, abs=1e-6) and r.end_error == pytest.approx(one_shot.end_error)


@pytest.mark.parametrize("build, solve, error, match", [
    (dict(intervals=1), {}, RbsteerError, "--intervals must be >= 2, got 1"),
    (dict(radius=-1.0), {}, RbsteerError, "--radius must be >= 0"),
    ({}, dict(x0=(0.5, 0.5), tau_max=50.0), RbsteerError, r"--x0 needs 3 finite values \(x1, x2, x3\)"),
    ({}, dict(x0=(0.5, 0.5, 0.5), tau_max=float("nan")), RbsteerError, "--tau-max must be > 0, got nan"),
    ({}, dict(x0=(0.5, 0.5, 0.5), tau_max=50.0, values=(900, 200, 600)), ParameterError, "triangle inequality"),
])
def test_solver_bad_input(build, solve, error, match):
    with pytest.raises(error, match=match):
        MinTimeSolver(rigid_body(), **{"intervals": 10, **build}).solve(**solve)


def test_cli_bad_input_is_one_line(capsys):
    assert main(["mintime", "--tau-max", "-5", "--intervals", "10"]) == 2
    err = capsys.readouterr().err
    assert err == "rbsteer: error: --tau-max must be > 0, got -5.0\n"

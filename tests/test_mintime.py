"""`rbsteer mintime`: the minimum time under a torque bound, on cases with a known answer, and the anchor."""

import json

import pytest

from design.errors import RbsteerError
from design.rigid_body import rigid_body
from rbsteer.cli import main
from rbsteer.mintime import min_time, switching_times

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

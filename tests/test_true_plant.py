"""Simulation with a bounded actuator, a true body apart from the controller's model, and measurement noise."""

import json

import numpy as np
import pytest

from design.errors import ParameterError, RbsteerError
from design.library import builtin
from rbsteer.cli import main
from rbsteer.simulate import make_setup, settle_time, simulate, with_true_plant
from rbsteer.sweep import sweep

HEAVIER = (990.0, 880.0, 660.0)


def run(mode="sampled", t_final=5.0, dt=1e-2, **kw):
    setup = make_setup(builtin("smooth-steering"), t_final=t_final, mode=mode, dt=dt)
    return simulate(with_true_plant(setup, **kw))


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_torque_is_clipped_per_axis(mode):
    free = run(mode)
    assert np.max(np.abs(free.tau)) > 1000  # smooth-steering asks for ~1,779 N m at the start
    tr = run(mode, tau_max=50.0)
    assert np.max(np.abs(tr.tau)) <= 50.0 + 1e-12
    assert np.any(np.isclose(np.abs(tr.tau), 50.0))
    assert not np.allclose(tr.x[-1], free.x[-1], atol=1e-3)


def test_clipped_sampled_and_continuous_agree_to_order_dt():
    a, b = run("sampled", dt=1e-3, tau_max=50.0), run("continuous", tau_max=50.0)
    assert np.max(np.abs(a.x[-1] - b.x[-1])) < 5e-3


def test_true_body_is_simulated_while_the_controller_keeps_its_model():
    same = run(body=(900.0, 800.0, 600.0))
    np.testing.assert_array_equal(same.x, run().x)
    heavy = run(body=HEAVIER)
    assert np.max(np.abs(heavy.x[-1] - same.x[-1])) > 1e-3
    # the heavier body through both integrators: they agree, so both use it
    cont = run("continuous", body=HEAVIER)
    assert np.max(np.abs(run(dt=1e-3, body=HEAVIER).x[-1] - cont.x[-1])) < 5e-3


def test_noise_is_seeded_and_needs_sampled_mode():
    a, b = run(noise=1e-3), run(noise=1e-3)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, run().x)
    assert not np.array_equal(a.x, run(noise=1e-3, seed=1).x)
    with pytest.raises(RbsteerError, match="--noise needs --mode sampled"):
        run("continuous", noise=1e-3)


@pytest.mark.parametrize("kw, error, match", [
    (dict(tau_max=0.0), RbsteerError, "--tau-max must be > 0"),
    (dict(noise=-1.0), RbsteerError, "--noise must be >= 0"),
    (dict(tol=0.0), RbsteerError, "--tol must be > 0"),
    (dict(body=(100.0, 100.0, 500.0)), ParameterError, "triangle"),
])
def test_bad_values(kw, error, match):
    with pytest.raises(error, match=match):
        run(**kw)


def test_settle_time_is_the_first_time_it_stays_below():
    t = np.arange(6.0)
    assert settle_time(t, [1, 0.1, 1, 0.1, 0.1, 0.1], 0.5) == 3.0
    assert settle_time(t, [0.1] * 6, 0.5) == 0.0
    assert settle_time(t, [1, 0.1, 0.1, 0.1, 0.1, 1], 0.5) is None


def test_simulate_cli_reports_the_settle_time(capsys):
    assert main(["simulate", "--design", "smooth-steering", "--mode", "sampled", "--dt", "0.01", "--t-final", "5",
                 "--tau-max", "50", "--body", "990,880,660", "--noise", "1e-3", "--tol", "2"]) == 0
    out = capsys.readouterr().out
    assert "|x| < 2 from then to the end: at t = 0 s" in out


def test_sweep_with_a_bound_and_a_true_body():
    rep = sweep(builtin("smooth-steering"), samples=4, t_final=20.0, dt=1e-2, tol=0.3, tau_max=50.0, body=HEAVIER)
    assert rep.tau_max == 50.0 and rep.body == list(HEAVIER)
    assert rep.fraction_converged > 0 and rep.settle_time is not None
    assert 0 <= rep.settle_time["0.0"] <= rep.settle_time["1.0"] <= 20.0


def test_sweep_cli_json(capsys):
    assert main(["sweep", "--design", "smooth-steering", "--samples", "2", "--t-final", "2", "--dt", "0.01",
                 "--tau-max", "50", "--body", "990,880,660", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tau_max"] == 50.0 and out["body"] == list(HEAVIER) and "settle_time" in out

"""The flight world (issue 18 §1): one name for its options, each still settable alone, in sweep and simulate;
campaigns of the NMPC designs in their generated C against the Python reference."""

from __future__ import annotations

import json
import shlex

import numpy as np
import pytest

from design.errors import RbsteerError
from design.library import builtin
from rbsteer.campaign import draw_body, draw_runs
from rbsteer.cli import main
from rbsteer.nmpc_campaign import _setup, run_nmpc_campaign
from rbsteer.world import WORLDS, resolve

NMPC = "nmpc-detumble-m4f"  # N = 12: the cheaper of the two


def test_the_flight_world_is_the_issues_options():
    w = resolve("flight")
    assert w == {"body_spread": 0.1, "noise": 1e-3, "gyro_dt": 1e-3, "tau_max": 50.0, "delay": 1, "t_final": 60.0,
                 "tol": 1e-3, "mode": "sampled"}
    assert resolve("flight", noise=0.0, tau_max=20.0, delay=0)["noise"] == 0.0  # an option given alone wins
    assert resolve("flight", tau_max=20.0)["tau_max"] == 20.0 and resolve("flight", delay=0)["delay"] == 0
    assert resolve(None) == resolve("ideal") and resolve(None)["noise"] == 0.0 and resolve(None)["t_final"] is None
    with pytest.raises(RbsteerError, match="unknown world 'moon'"):
        resolve("moon")


def test_every_world_is_a_choice_of_both_commands(capsys):
    for command in ("sweep", "simulate"):
        assert main([command, "--help"]) == 0
        out = " ".join(capsys.readouterr().out.split())
        assert "--world {" + ",".join(WORLDS) + "}" in out and "docs/worlds.md" in out
    assert main(["sweep", "--design", "paper-known", "--world", "moon"]) == 2
    assert "invalid choice: 'moon'" in capsys.readouterr().err


def test_simulate_in_the_flight_world_flies_the_body_sweep_draws_first(capsys):
    d = builtin("fast-steering")
    assert main(["simulate", "--design", "fast-steering", "--world", "flight", "--seed", "5", "--t-final", "0.05"]) == 0
    out = capsys.readouterr().out
    body = draw_body(d.plant, d.plant.numeric_values, 0.1, 5)
    from rbsteer.simulate import make_setup

    run0 = draw_runs(make_setup(d, mode="sampled"), 3, 0.5, 5, 0.1)[0]
    assert body == run0.body and body != tuple(d.plant.numeric_values)
    assert all(abs(b / n - 1) <= 0.1 for b, n in zip(body, d.plant.numeric_values))
    assert "world flight:" in out and f"({', '.join(f'{v:.6g}' for v in body)}), drawn from --seed 5" in out
    assert "sampled, t = 0.05 s" in out  # the world's mode and the option given alone


def test_the_flight_worlds_options_reach_the_runs(capsys):
    assert main(["sweep", "--design", "paper-known", "--world", "flight", "--samples", "3", "--t-final", "0.2",
                 "--scheduler", "threads", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert (rep["body_spread"], rep["noise"], rep["tau_max"], rep["delay"], rep["dt"], rep["tol"]) == (
        0.1, 1e-3, 50.0, 1, 1e-3, 1e-3)
    fixed = rep["fixed_start"]  # the design's x(0), the same bodies and noise
    assert fixed["x0"] == [0.5, 0.5, 0.5] and 0.0 <= fixed["fraction_settled"] <= 1.0
    assert "--x0 0.5,0.5,0.5" in fixed["worst"]["command"] and "--noise 0.001" in fixed["worst"]["command"]
    assert main(["sweep", "--design", "paper-known", "--samples", "2", "--t-final", "0.2", "--scheduler", "threads",
                 "--json"]) == 0
    assert "fixed_start" not in json.loads(capsys.readouterr().out)  # the ideal world's JSON as it was


def test_an_nmpc_campaign_in_c_is_the_python_reference():
    """The generated C step through harness/nmpc_runs.py against design.rti.closed_loop: the same draws (bodies,
    x(0), the noise), the clip and the lag, run for run."""
    d = builtin(NMPC)
    kw = dict(samples=3, seed=4, t_final=6.0, body_spread=0.1, noise=1e-3, tau_max=40.0, delay=1, keep_outcomes=True)
    c, ref = run_nmpc_campaign(d, backend="c", **kw), run_nmpc_campaign(d, backend="casadi", **kw)
    for oc, oref in zip(c.extra["outcomes"], ref.extra["outcomes"]):
        assert np.max(np.abs(np.array(oc.x_final) - oref.x_final)) <= 1e-9
        assert oc.peak_tau == pytest.approx(oref.peak_tau, rel=1e-12) and oc.peak_tau <= 40.0
        assert oc.settle_time == oref.settle_time and oc.bad_rc == 0 and oc.v_nonincreasing is None
    assert c.fraction_v_nonincreasing is None and c.extra["lag"] == 1e-3
    without = run_nmpc_campaign(d, backend="c", **dict(kw, delay=0))
    assert without.extra["outcomes"][0].x_final != c.extra["outcomes"][0].x_final  # the lag acts


def test_the_worst_nmpc_runs_command_reproduces_it_alone(capsys):
    d = builtin(NMPC)
    rep = run_nmpc_campaign(d, samples=3, seed=1, t_final=4.0, body_spread=0.1, noise=1e-3, tau_max=50.0, delay=1)
    argv = shlex.split(rep.worst["command"])
    assert argv[:2] == ["rbsteer", "simulate"] and "--delay" in argv and "--seed" in argv
    assert main(argv[1:]) == 0
    out = capsys.readouterr().out
    x = [float(t.split(" = ")[1].split()[0]) for t in out.splitlines()[0].split(": ", 1)[1].split(";")[0].split(", ")]
    assert np.allclose(x, rep.worst["x_final"], rtol=1e-5, atol=1e-9)


def test_an_nmpc_campaign_refuses_bad_input_in_one_line(capsys):
    d = builtin(NMPC)
    with pytest.raises(RbsteerError, match="must be shorter than the controller.s sample"):
        _setup(d, None, None, 1e-3, None, None, 0.0, 200, None)  # 200 gyro samples = its 0.2 s sample
    with pytest.raises(RbsteerError, match="--noise must be >= 0"):
        _setup(d, None, None, 1e-3, None, None, -1.0, 0, None)
    assert main(["sweep", "--design", NMPC, "--samples", "2", "--tau-max", "-3"]) == 2
    err = capsys.readouterr().err
    assert "--tau-max must be > 0" in err and err.count("\n") == 1


def test_each_run_is_set_against_its_own_minimum_time():
    from rbsteer.references import ratios, summary

    r = ratios([10.0, None, 30.0, 5.0], [8.0, 20.0, None, 5.0])
    assert r[0] == 1.25 and np.isinf(r[1]) and np.isnan(r[2]) and r[3] == 1.0
    s = summary([10.0, None, 30.0, 5.0], [8.0, 20.0, None, 70.0], t_final=60.0)
    assert (s["runs"], s["with_reference"], s["unsettled"], s["over_t_final"]) == (4, 3, 1, 1)
    assert s["ratio_median"] == pytest.approx(10 / 8) and s["ratio_p95"] is None  # the unsettled run: inf
    assert s["t_min_median"] == 20.0


def test_the_flight_section_names_each_target_it_misses():
    from rbsteer.flight_bench import TARGETS, FlightRow

    def row(name, settled, median, p95):
        return FlightRow(name, 1000, settled, median, p95, 100, 2, 0, None)

    assert row("ekf-nmpc-detumble", 0.995, 1.05, 1.2).missed() == []
    assert row("ekf-nmpc-detumble", 0.90, 1.24, None).missed() == [
        "settled 90.0% < 99%", "ratio median 1.24 > 1.1", "ratio p95 inf > 1.3"]
    assert row("ekf-fast-steering", 0.96, 1.6, None).missed() == ["ratio median 1.6 > 1.5"]
    assert row("fast-steering", 0.0, None, None).missed() == [] and "fast-steering" not in TARGETS


def test_sweep_reference_needs_a_torque_bound(capsys):
    assert main(["sweep", "--design", "paper-known", "--samples", "2", "--t-final", "0.1", "--reference", "1",
                 "--scheduler", "threads"]) == 2
    err = capsys.readouterr().err
    assert "--reference needs a torque bound" in err and err.count("\n") == 1


@pytest.mark.c
def test_bench_flies_the_flight_world_for_the_designs_given(capsys):
    assert main(["bench", "--design", "fast-steering", "--calls", "200", "--runs", "1", "--no-callgrind",
                 "--latency-runs", "0", "--campaign-runs", "0", "--fuzz-seconds", "0", "--flight-runs", "2",
                 "--flight-references", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["flight"]
    assert [(r["design"], r["runs"], r["references"]) for r in rows] == [("fast-steering", 2, 1)]
    assert rows[0]["targets"] is None and rows[0]["missed"] == [] and rows[0]["non_ok"] == 0

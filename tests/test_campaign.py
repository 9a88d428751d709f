"""Monte Carlo campaigns: the draws, the compiled runs against CasADi's, the worst run's command."""

from __future__ import annotations

import json
import re
import shlex

import numpy as np
import pytest

from design.library import builtin
from harness.run import CLOSED_LOOP_TOL
from rbsteer import cli
from rbsteer.campaign import MAX_DELAY, draw_runs, run_campaign
from rbsteer.cli import main
from rbsteer.simulate import make_setup, read_csv, with_true_plant

pytestmark = pytest.mark.c

WORLD = dict(body_spread=0.1, noise=1e-3, tau_max=50.0, delay=1)


def test_the_draws_are_reproducible_and_keep_the_triangle_inequalities():
    d = builtin("smooth-steering")
    setup = make_setup(d, mode="sampled")
    a, b = draw_runs(setup, 200, 0.5, 4, 0.1), draw_runs(setup, 200, 0.5, 4, 0.1)
    assert a == b and a != draw_runs(setup, 200, 0.5, 5, 0.1)
    base = np.array(setup.plant_params)
    for r in a:
        ratio = np.array(r.body) / base
        assert np.all(np.abs(ratio - 1) <= 0.1) and d.plant.valid(r.body)
    assert len({r.seed for r in a}) == 200


@pytest.mark.parametrize("name", ["smooth-steering", "paper-adaptive"])
def test_the_compiled_runs_follow_casadis(name):
    """The same 20 runs both ways, the state compared at 0.5, 1 and 2 s within the harness's tolerance."""
    d = builtin(name)
    tol = CLOSED_LOOP_TOL["double"]
    for t_final in (0.5, 1.0, 2.0):
        kw = dict(samples=20, seed=11, t_final=t_final, keep_outcomes=True, **WORLD)
        c, ref = run_campaign(d, backend="c", **kw), run_campaign(d, backend="casadi", **kw)
        for oc, oref in zip(c.extra["outcomes"], ref.extra["outcomes"]):
            err = np.abs(np.array(oc.x_final) - oref.x_final) / np.maximum(1, np.abs(oref.x_final))
            assert np.max(err) <= tol
            assert oc.v_nonincreasing == oref.v_nonincreasing and oc.bad_rc == 0
            assert oc.peak_tau == pytest.approx(oref.peak_tau, rel=tol)
        assert c.fraction_settled == ref.fraction_settled


@pytest.mark.parametrize("delay", [0, 1])  # simulate's two sampled paths: without and with a delay
def test_the_worst_runs_command_reproduces_it_alone(tmp_path, delay):
    d = builtin("smooth-steering")
    rep = run_campaign(d, samples=6, seed=2, t_final=1.0, tol=0.2, **{**WORLD, "delay": delay})
    argv = shlex.split(rep.worst["command"])
    assert argv[:2] == ["rbsteer", "simulate"]
    csv = tmp_path / "worst.csv"
    assert main(argv[1:] + ["--csv", str(csv)]) == 0
    headers, data = read_csv(csv)
    x = data[-1, 1:1 + d.plant.nx]
    assert np.max(np.abs(x - rep.worst["x_final"])) <= CLOSED_LOOP_TOL["double"]
    assert np.linalg.norm(x) == pytest.approx(rep.final_norm["1.0"], rel=1e-9)


def test_sweep_writes_one_json_line_a_run_and_a_summary(tmp_path, capsys):
    out = tmp_path / "runs.jsonl"
    assert main(["sweep", "--design", "paper-known", "--samples", "5", "--t-final", "0.5", "--body-spread", "0.1",
                 "--noise", "1e-3", "--tau-max", "50", "--delay", "2", "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 5 and [r["run"] for r in rows] == list(range(5))
    assert {"x0", "body", "seed", "delay", "x_final", "settle_time", "v_nonincreasing", "peak_tau"} <= set(rows[0])
    assert rep["bad_rc"] == 0 and rep["delay"] == 2 and rep["peak_tau"] <= 50.0
    assert "--delay 2" in rep["worst"]["command"] and "--seed" in rep["worst"]["command"]


def test_the_delay_bound_is_one_number():
    assert cli.MAX_DELAY == MAX_DELAY


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--design", "paper-known", "--delay", "1"], "--delay needs --mode sampled"),
    (["simulate", "--design", "paper-known", "--mode", "sampled", "--delay", "-1"], "--delay must be >= 0"),
    (["sweep", "--design", "paper-known", "--delay", "1001"], "--delay must be <= 1000"),
    (["sweep", "--design", "paper-known", "--body-spread", "1"], "--body-spread must be in [0, 1)"),
    (["sweep", "--design", "paper-known", "--noise", "-1"], "--noise must be >= 0"),
])
def test_campaign_options_are_refused_in_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_the_campaign_flags_change_no_bit_of_a_run(tmp_path):
    """-O3 -flto -march=native -ffp-contract=off against plain -O2: the same runs, bit for bit, in any chunking."""
    from harness.compiled import build_runner

    d = builtin("paper-adaptive")
    setup = with_true_plant(make_setup(d, t_final=0.5, mode="sampled"), tau_max=50.0, noise=1e-3, delay=1)
    runs = draw_runs(setup, 6, 0.5, 3, 0.1)
    plain = build_runner(setup, tmp_path / "plain", flags=("-O2",)).batch(runs)
    fast = build_runner(setup, tmp_path / "fast")
    assert "-O3" in fast.flags and "-ffp-contract=off" in fast.flags
    for got in (fast.batch(runs), fast.batch(runs[:1]) + fast.batch(runs[1:])):
        assert [(list(a[0]), *a[1:]) for a in got] == [(list(b[0]), *b[1:]) for b in plain]


def test_the_lane_plant_is_casadis_function_bit_for_bit(tmp_path):
    """The plant the campaign runs on LANES runs a call gives, lane by lane, CasADi's own evaluation of it."""
    import ctypes
    import subprocess

    from codegen.sampled import plant_rk4
    from harness.build import find_compiler
    from harness.compiled import LANES, _write_lanes_c

    plant = builtin("paper-adaptive").plant
    f = plant_rk4(plant, 4, "lane_plant")
    _write_lanes_c(f, "lane_plant", LANES, tmp_path)
    lib = tmp_path / "liblane.so"
    subprocess.run([find_compiler(), "-std=c99", "-O3", "-ffp-contract=off", "-fPIC", "-shared",
                    str(tmp_path / "lane_plant.c"), "-o", str(lib), "-lm"], check=True)
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (plant.nx, LANES))
    tau = rng.uniform(-50, 50, (plant.nu, LANES))
    pp = np.array(plant.defaults, float)[:, None] * rng.uniform(0.9, 1.1, (len(plant.params), LANES))
    dt = np.full((1, LANES), 1e-3)
    out = np.zeros((plant.nx, LANES))
    ptr = ctypes.POINTER(ctypes.c_double)
    args = [np.ascontiguousarray(a) for a in (x, tau, pp, dt)]
    ctypes.CDLL(str(lib)).lane_plant(*(a.ctypes.data_as(ptr) for a in args), out.ctypes.data_as(ptr))
    for lane in range(LANES):
        want = f(x[:, lane], tau[:, lane], pp[:, lane], 1e-3).full().ravel()
        assert out[:, lane].tolist() == want.tolist()


def test_sweep_text_gives_the_peak_torque_with_its_unit(capsys):
    assert main(["sweep", "--design", "paper-known", "--samples", "3", "--t-final", "0.2"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if "peak torque:" in ln)
    assert re.search(r"peak torque: [0-9.e+-]+ N m;", line), line  # the plant's input unit

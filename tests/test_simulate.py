"""Simulation, figures and sweeps: behaviour against the proofs, O(dt) agreement, round trips."""

from pathlib import Path

import numpy as np
import pytest

from design.library import builtin
from rbsteer.cli import main
from rbsteer.simulate import make_setup, read_csv, simulate, write_csv
from rbsteer.sweep import sweep

RATE_DAMPER = str(Path(__file__).parent / "designs" / "rate_damper.py")


def test_smooth_steering_v_non_increasing_and_x_to_zero():
    d = builtin("smooth-steering")
    tr = simulate(make_setup(d))
    dV = np.diff(tr.V)
    assert np.all(dV <= 1e-12 * np.maximum(1, tr.V[:-1]))
    norms = np.linalg.norm(tr.x, axis=1)
    at = [np.searchsorted(tr.t, t) for t in (10, 50, 100, 200)]
    assert all(norms[a] > norms[b] for a, b in zip(at, at[1:]))
    assert norms[-1] < 0.1
    # the centre-manifold rate |x3| ~ (2 k t)^(-1/2), k = 1, at t = 200 s
    assert abs(abs(tr.x[-1, 2]) - (2 * 200.0) ** -0.5) < 0.2 * (2 * 200.0) ** -0.5


def test_paper_known_ends_on_the_equilibrium_line_not_at_zero():
    tr = simulate(make_setup(builtin("paper-known"), t_final=40))
    x1, x2, x3 = tr.x[-1]
    eta, tt = tr.xi[-1]
    assert abs(x1) < 1e-8 and abs(x2) < 1e-8 and abs(tt) < 1e-8
    assert x3 == pytest.approx(23 / 48, abs=1e-7)  # verify's exact limit x3(0) - J12 x1(0)^2 / 2
    assert eta == pytest.approx(-x3, abs=1e-7)


def test_paper_adaptive_ends_on_the_equilibrium_line_not_at_zero():
    tr = simulate(make_setup(builtin("paper-adaptive"), t_final=40))
    x1, x2, x3 = tr.x[-1]
    eta, tt = tr.xi[-1][:2]
    assert abs(x1) < 1e-6 and abs(x2) < 1e-6 and abs(tt) < 1e-6
    assert abs(x3 + eta) < 1e-6 and x3 > 0.4


def test_continuous_and_sampled_agree_to_first_order_in_dt():
    d = builtin("paper-known")
    ref = simulate(make_setup(d, t_final=5))
    errs = []
    for dt in (1e-2, 1e-3):
        tr = simulate(make_setup(d, t_final=5, mode="sampled", dt=dt))
        assert tr.t[-1] == pytest.approx(5.0)
        errs.append(np.max(np.abs(tr.x[-1] - ref.x[-1])))
    assert errs[1] < 2e-3
    assert 5 < errs[0] / errs[1] < 20  # zero-order hold: error O(dt)


def test_csv_round_trips(tmp_path):
    tr = simulate(make_setup(builtin("paper-adaptive"), t_final=2))
    path = tmp_path / "run.csv"
    write_csv(tr, path)
    headers, data = read_csv(path)
    assert headers == [h for h, _ in tr.columns()]
    assert "tau1 [N m]" in headers and "t [s]" in headers and "J23_hat [1]" in headers
    assert np.array_equal(data, np.column_stack([c for _, c in tr.columns()]))


def test_simulate_cli_writes_plot_and_csv(tmp_path, capsys):
    png, csv = tmp_path / "a.png", tmp_path / "a.csv"
    assert main(["simulate", "--design", RATE_DAMPER, "--mode", "sampled", "--t-final", "2",
                 "--gains", "c=3", "--plot", str(png), "--csv", str(csv)]) == 0
    assert png.stat().st_size > 10_000 and csv.stat().st_size > 1000
    assert "rate-damper, sampled, t = 2 s" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--x0", "1,2"], "--x0 needs 3 numbers"),
    (["--x0", "1,a,2"], "is not a comma-separated list of numbers"),
    (["--xi0", "1"], "--xi0 needs 2 numbers"),
    (["--mode", "sampled", "--dt", "-1"], "--dt must be > 0 s"),
    (["--t-final", "0"], "--t-final must be > 0 s"),
    (["--gains", "k=1"], "unknown gain 'k' for design paper-known"),
    (["--inertia", "1,1,5"], "triangle inequality"),
    (["--plot", "x.gif"], "must end in .png, .svg, .pdf"),
])
def test_simulate_bad_input_is_one_line(capsys, args, message):
    assert main(["simulate", "--design", "paper-known", "--t-final", "1", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_figures_are_written(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path)]) == 0
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 6 and all(p.stat().st_size > 20_000 for p in pngs)
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_sweep_is_reproducible_and_reports_the_findings():
    d = builtin("paper-known")
    a = sweep(d, samples=12, seed=7, t_final=10).as_dict()
    b = sweep(d, samples=12, seed=7, t_final=10).as_dict()
    c = sweep(d, samples=12, seed=8, t_final=10).as_dict()
    assert a == b and a != c
    assert a["fraction_converged"] == 0.0  # x3 stays put
    assert a["fraction_v_nonincreasing"] == 1.0
    final = a["final_states"]
    assert final["x1"]["1.0"] < 1e-2 and final["x2"]["1.0"] < 1e-2 and final["x3"]["0.5"] > 0.05


def test_sweep_json_is_quiet(capsys):
    assert main(["sweep", "--design", "smooth-steering", "--samples", "4", "--t-final", "1", "--json"]) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and '"fraction_v_nonincreasing": 1.0' in cap.out

"""Compositions (issue 18 §3): an estimator feeding a controller, as a value; its loop in C against the Python
reference; the re-plan rule that keeps a plan made for another body from being flown."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from design.composition import Composition
from design.errors import DesignError
from design.library import builtin
from design.library.compositions import COMPOSITIONS, inertia
from rbsteer.cli import main

# The worst run of a 100-run flight-world sweep before the re-plan on J12's change (seed 0, run 5): a body whose
# J12 is 0.035, a fifth of the model's; the minimum time from this x(0) on it is 18.25 s (rbsteer mintime).
SLOW_BODY = (832.9604807668104, 812.7606598460391, 577.7614110719862)
SLOW_X0 = (-0.2566769843141257, -0.19077561427309833, -0.11087066732313844)
SLOW_SEED = 1291258737


def test_the_inertia_map_inverts_the_estimates_of_any_body():
    rng = np.random.default_rng(3)
    for _ in range(50):
        j1, j2, j3 = (900 * rng.uniform(0.6, 1.4), 800 * rng.uniform(0.6, 1.4), 600 * rng.uniform(0.6, 1.4))
        if not (j1 + j2 >= j3 and j2 + j3 >= j1 and j3 + j1 >= j2):
            continue
        e = {"J23": (j2 - j3) / j1, "J31": (j3 - j1) / j2, "J12": (j1 - j2) / j3, "b1": 1 / j1, "b2": 1 / j2}
        assert np.allclose(inertia(e), (j1, j2, j3), rtol=1e-12)


def test_a_composition_refuses_what_cannot_be_wired():
    good = COMPOSITIONS["ekf-nmpc-detumble"]()
    with pytest.raises(DesignError, match="not the plant's"):
        dataclasses.replace(good, parameters=lambda e: (1 / e["b1"], 1 / e["b2"], 600.0 * 1.01))
    with pytest.raises(DesignError, match="does not estimate"):
        dataclasses.replace(good, replan_on=("j9",))
    with pytest.raises(DesignError, match="whole number of gyro samples"):
        dataclasses.replace(good, gyro_dt=0.003)
    with pytest.raises(DesignError, match="replan_change must be >= 0"):
        dataclasses.replace(good, replan_change=-1.0)
    assert good.every == 200 and COMPOSITIONS["ekf-fast-steering"]().every == 1


def test_the_replan_rule():
    c = COMPOSITIONS["ekf-nmpc-detumble"]()
    assert not c.replans((0.16,), None)  # not started: nothing to re-plan
    assert c.replans((-0.01,), (0.16,))  # the sign of J12 changed
    assert c.replans((0.035,), (0.167,)) and not c.replans((0.15,), (0.167,))  # by more than a quarter, or not
    sign_only = dataclasses.replace(c, replan_change=0.0)
    assert not sign_only.replans((0.035,), (0.167,)) and sign_only.replans((-0.035,), (0.167,))


@pytest.mark.c
@pytest.mark.parametrize("name, t_final", [("ekf-nmpc-detumble", 3.0), ("ekf-fast-steering", 0.4)])
def test_the_composed_loop_in_c_is_the_python_reference(tmp_path, name, t_final):
    """harness/composed.c (both parts' generated C, the map's CasADi C) against rbsteer.composed_sim, the same
    noise stream, the clip and the lag: the true state and every estimator output, to the bit in double."""
    from harness.composed_runs import build_composed_runner
    from rbsteer.composed_sim import simulate_composed

    c = COMPOSITIONS[name]()
    runner = build_composed_runner(c, tmp_path)
    body, x0 = (950.0, 780.0, 620.0), (0.5, -0.3, 0.4)
    got = runner.batch(list(c.controller.vector_defaults), [(body, x0, 11)], int(round(t_final / c.gyro_dt)),
                       delay=1, clip=50.0, sigma=1e-3)[0]
    from rbsteer.kinds import part

    ref = simulate_composed(c, part(c.controller).reference(c.controller), x0=x0, t_final=t_final, body=body,
                            tau_max=50.0, noise=1e-3, seed=11, delay=1)
    assert np.max(np.abs(np.array(got.x_end) - ref.x[-1])) <= 1e-12
    assert np.max(np.abs(np.array(got.out_end) - ref.estimates[-1])) <= 1e-12
    assert (got.replans, got.refused, got.non_ok_estimator, got.non_ok_controller) == (ref.replans, ref.refused, 0, 0)
    if name == "ekf-nmpc-detumble":
        assert got.replans >= 1  # J12 = (950 - 780)/620 = 0.27 against the model's 0.167: re-planned


@pytest.mark.c
def test_a_plan_for_the_wrong_body_is_not_flown(tmp_path):
    """On a body whose J12 is a fifth of the model's, the composition without the re-plan on J12's change keeps the
    plan (and the monitor's yardstick) of the nominal body, hands over to the damping fallback, which cannot touch
    x3, and ends with x3 held; with it, the loop settles."""
    from harness.composed_runs import build_composed_runner

    c = COMPOSITIONS["ekf-nmpc-detumble"]()
    runs = [(SLOW_BODY, SLOW_X0, SLOW_SEED)]
    p = list(c.controller.vector_defaults)
    replanned = build_composed_runner(c, tmp_path / "a").batch(p, runs, 60_000, delay=1, clip=50.0, sigma=1e-3)[0]
    kept = build_composed_runner(dataclasses.replace(c, replan_change=0.0), tmp_path / "b").batch(
        p, runs, 60_000, delay=1, clip=50.0, sigma=1e-3)[0]
    assert replanned.settled_at > 0 and replanned.replans >= 1
    assert kept.settled_at == -1 and abs(kept.x_end[2]) > 0.05 and kept.replans == 0


def test_simulate_flies_a_composition_and_refuses_what_it_does_not_take(capsys):
    assert main(["simulate", "--design", "ekf-fast-steering", "--world", "flight", "--t-final", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "ekf-fast-steering, estimator every 0.001 s, controller every 0.001 s, t = 0.3 s" in out
    assert "estimates at the end against the true body: J23 " in out and "re-plans" in out
    for argv, message in ((["--gains", "k=1"], "unknown gain 'k'"), (["--inertia", "900,800,600"], "no --inertia"),
                          (["--dt", "0.01"], "--dt 0.01 s is not its own"), (["--mode", "continuous"], "continuous")):
        assert main(["simulate", "--design", "ekf-fast-steering", *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


@pytest.mark.c
def test_sweep_runs_a_composition_in_c(capsys):
    assert main(["sweep", "--design", "ekf-fast-steering", "--world", "flight", "--samples", "2", "--t-final", "0.2",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["design"] == "ekf-fast-steering" and rep["bad_rc"] == 0 and rep["fraction_v_nonincreasing"] is None
    assert rep["fixed_start"]["x0"] == [0.5, 0.5, 0.5] and "harness processes" in rep["executor"]


def test_compositions_are_loaded_by_name_and_not_among_the_built_ins():
    from design.library import ALL
    from design.loader import load_design

    assert isinstance(load_design("ekf-nmpc-detumble"), Composition)
    assert not set(COMPOSITIONS) & set(ALL)
    assert builtin("ekf-rigid-body").estimated_names == ("J23", "J31", "J12", "b1", "b2")


def test_the_nmpcs_cold_guess_of_the_time_follows_the_body():
    """time_guess: 21.8 s on the model from (0.5, 0.5, 0.5) (the minimum time is 20.0 s), longer as |J12| shrinks,
    never above t_cap (the NMPC's rule t_guess <= t_cap), the same on CasADi as on floats (the C's map)."""
    import casadi as ca

    from design.library.compositions import time_guess

    def est(j1, j2, j3):
        return {"J23": (j2 - j3) / j1, "J31": (j3 - j1) / j2, "J12": (j1 - j2) / j3, "b1": 1 / j1, "b2": 1 / j2}

    g = {"tau_max": 50.0}
    x = [0.5, 0.5, 0.5]
    assert time_guess(est(900, 800, 600), x, g)["t_guess"] == pytest.approx(21.8, abs=0.05)
    slow = time_guess(est(833.5, 841.9, 655.1), [-0.39, -0.04, -0.21], g)["t_guess"]  # mintime: 42.1 s
    assert 30 < slow < 50
    assert time_guess(est(850, 849.999, 600), x, g)["t_guess"] == 100.0
    e = {k: ca.SX.sym(k) for k in ("J23", "J31", "J12", "b1", "b2")}
    xs = [ca.SX.sym(f"x{i}") for i in range(3)]
    f = ca.Function("f", [*e.values(), *xs], [time_guess(e, xs, g)["t_guess"]])
    assert float(f(*est(900, 800, 600).values(), *x)) == time_guess(est(900, 800, 600), x, g)["t_guess"]

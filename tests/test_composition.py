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
    plan (and the monitor's yardstick) of the nominal body, hands over to the fallback, which can drain x3 only
    slowly through this J12, and ends with x3 far from rest; with it, the loop settles."""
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


@pytest.mark.c
def test_the_composed_loop_in_float_follows_the_python_reference(tmp_path):
    """ekf-fast-steering's parts are validated in float: its loop built in float (its glue, both parts) stays with the
    Python reference, the same noise and world: measured at 2 s, 1.1e-6 rad/s on the true state and 1.8e-5 of each
    estimate; asserted at 1e-4 rad/s and 1e-3 (and to the bit in double, above)."""
    from harness.composed_runs import build_composed_runner
    from rbsteer.composed_sim import simulate_composed
    from rbsteer.kinds import part

    c = COMPOSITIONS["ekf-fast-steering"]()
    body, x0, t_final = (950.0, 780.0, 620.0), (0.5, -0.3, 0.4), 2.0
    got = build_composed_runner(c, tmp_path, real="float").batch(
        list(c.controller.vector_defaults), [(body, x0, 11)], int(round(t_final / c.gyro_dt)), delay=1, clip=50.0,
        sigma=1e-3)[0]
    ref = simulate_composed(c, part(c.controller).reference(c.controller), x0=x0, t_final=t_final, body=body,
                            tau_max=50.0, noise=1e-3, seed=11, delay=1)
    assert (got.non_ok_estimator, got.non_ok_controller, got.non_finite, got.refused) == (0, 0, 0, 0)
    assert 0 < np.max(np.abs(np.array(got.x_end) - ref.x[-1])) <= 1e-4  # float, not double: it differs
    est, want = np.array(got.out_end[:8]), ref.estimates[-1][:8]
    assert np.max(np.abs(est - want) / np.abs(want)) <= 1e-3


def test_a_composition_is_built_only_in_the_precisions_of_both_parts(tmp_path):
    from design.errors import RbsteerError
    from harness.composed_runs import build_composed_runner

    c = COMPOSITIONS["ekf-nmpc-detumble"]()
    assert c.precisions == ("double",) and COMPOSITIONS["ekf-fast-steering"]().precisions == ("double", "float")
    with pytest.raises(RbsteerError, match="ekf-nmpc-detumble is validated in double only, not float"):
        build_composed_runner(c, tmp_path, real="float")


def test_the_header_states_the_call_sequence():
    """generated_c/<composition>.h names each call in the order the loop makes it, and the rates."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "generated_c" / "rbs_ekf_nmpc_detumble.h").read_text()
    head = text[:text.index("#ifndef")]
    calls = ["rbs_ekf_rigid_body_init", "rbs_nmpc_detumble_params_set", "rbs_ekf_nmpc_detumble_watch_init",
             "rbs_ekf_rigid_body_step(&es, &ep, y, tau_applied", "rbs_ekf_nmpc_detumble_replan(&watch, out, &cold)",
             "rbs_nmpc_detumble_init(&cs)", "rbs_ekf_nmpc_detumble_controller_params(out, base, values)",
             "rbs_nmpc_detumble_params_set(&cp, values)", "rbs_nmpc_detumble_step(&cs, &cp, out"]
    flat = " ".join(line.lstrip(" *") for line in head.splitlines())
    at = 0
    for call in calls:  # each after the one before
        at = flat.index(call, at) + len(call)
    assert "#define RBS_EKF_NMPC_DETUMBLE_EVERY 200" in text and "(200 gyro samples" in flat
    assert "J12 (out[5])" in text and "t_guess from them" in flat


GLUE_CHECK = r"""
#include "rbs_ekf_nmpc_detumble.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
#define NO RBS_EKF_NMPC_DETUMBLE_NO
#define NP RBS_EKF_NMPC_DETUMBLE_NP
#define FAIL(what) do { printf("FAIL %s\n", what); return 1; } while (0)
int main(void)
{
    rbs_ekf_nmpc_detumble_watch w, copy;
    rbsteer_real out[NO], base[NP], v[NP];
    int cold = 7, i;
    rbs_nmpc_detumble_params p;
    for (i = 0; i < NO; ++i) out[i] = 1e-6;
    out[0] = 0.5; out[1] = 0.5; out[2] = 0.5; out[3] = 200.0 / 900.0; out[4] = -300.0 / 800.0; out[5] = 0.16667;
    out[6] = 1.0 / 900.0; out[7] = 1.0 / 800.0;
    rbs_nmpc_detumble_params_default(&p);
    memcpy(base, &p, sizeof base);
    if (rbs_ekf_nmpc_detumble_watch_init(NULL) != RBSTEER_ERR_NULL) FAIL("watch_init NULL");
    rbs_ekf_nmpc_detumble_watch_init(&w);
    if (rbs_ekf_nmpc_detumble_replan(&w, NULL, &cold) != RBSTEER_ERR_NULL || cold != 0) FAIL("replan NULL");
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_OK || cold != 0 || w.started != 1) FAIL("first");
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_OK || cold != 0) FAIL("same");
    out[5] = 0.2; /* +20%: kept */
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_OK || cold != 0) FAIL("20%");
    out[5] = 0.21; /* +26% of the value at the last cold start: re-plan, and the watch moves */
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_OK || cold != 1 || w.then[0] != out[5]) FAIL("26%");
    out[5] = -0.01; /* a change of sign */
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_OK || cold != 1) FAIL("sign");
    memcpy(&copy, &w, sizeof w);
    out[5] = (rbsteer_real)NAN;
    cold = 7;
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_ERR_X || cold != 0 || memcmp(&w, &copy, sizeof w))
        FAIL("replan NaN");
    out[5] = 0.16667;
    w.started = 2;
    memcpy(&copy, &w, sizeof w);
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_ERR_STATE || memcmp(&w, &copy, sizeof w))
        FAIL("replan state");
    w.started = 1;
    w.then[0] = (rbsteer_real)INFINITY;
    if (rbs_ekf_nmpc_detumble_replan(&w, out, &cold) != RBSTEER_ERR_STATE) FAIL("replan state inf");
    if (rbs_ekf_nmpc_detumble_controller_params(out, base, v) != RBSTEER_OK) FAIL("map");
    if (fabs(v[0] - 900.0) > 1.0 || fabs(v[1] - 800.0) > 1.0 || fabs(v[2] - 600.0) > 1.0) FAIL("map values");
    if (rbs_nmpc_detumble_params_set(&p, v) != RBSTEER_OK) FAIL("map values refused");
    if (rbs_ekf_nmpc_detumble_controller_params(out, base, NULL) != RBSTEER_ERR_NULL) FAIL("map NULL");
    out[6] = (rbsteer_real)NAN;
    if (rbs_ekf_nmpc_detumble_controller_params(out, base, v) != RBSTEER_ERR_X || v[0] != 0) FAIL("map NaN");
    out[6] = 1.0 / 900.0;
    base[4] = (rbsteer_real)INFINITY;
    if (rbs_ekf_nmpc_detumble_controller_params(out, base, v) != RBSTEER_ERR_PARAM || v[0] != 0) FAIL("map base");
    base[4] = 1.0;
    out[6] = 0.0; /* 1/b1: not finite */
    if (rbs_ekf_nmpc_detumble_controller_params(out, base, v) != RBSTEER_ERR_RESULT || v[0] != 0) FAIL("map result");
    printf("OK\n");
    return 0;
}
"""


@pytest.mark.c
def test_the_glue_keeps_the_contract(tmp_path):
    """The composition's own functions: the re-plan rule (a change of sign, or by more than a quarter of the value
    at the last cold start; the first call never), and the codes in their order, the watch untouched and the
    values zero on error; under AddressSanitizer and UBSan."""
    import subprocess

    from codegen.generate import generate
    from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
    from harness.build import SANITIZE_FLAGS, find_compiler, link_program

    c = COMPOSITIONS["ekf-nmpc-detumble"]()
    generate([c], tmp_path / "c")
    (tmp_path / "check.c").write_text(GLUE_CHECK)
    cc = find_compiler()
    units = [(tmp_path / "c" / f"{q}.c", list(STRICT_FLAGS)) for q in
             ("rbs_ekf_nmpc_detumble", "rbs_ekf_nmpc_detumble_casadi", "rbs_nmpc_detumble", "rbs_nmpc_detumble_casadi")]
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", *SANITIZE_FLAGS, f"-I{tmp_path / 'c'}"]
    exe = link_program(cc, common, units + [(tmp_path / "check.c", ["-Wno-error"])], tmp_path / "check", sanitize=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "OK", run.stdout + run.stderr


@pytest.mark.c
def test_rbsteer_harness_checks_a_composition_in_each_precision_both_parts_allow(capsys):
    assert main(["harness", "--design", "ekf-fast-steering", "--real", "float"]) == 0
    out = capsys.readouterr().out
    assert "2 passed, 0 failed" in out and "FAIL" not in out
    main(["harness", "--design", "ekf-nmpc-detumble", "--real", "float"])
    assert "nmpc-detumble is validated in double only" in capsys.readouterr().out
    assert main(["harness", "--design", "ekf-fast-steering", "--target", "cortex-m4f"]) != 0
    assert "a composition runs on the host only" in " ".join(capsys.readouterr())


@pytest.mark.c
def test_a_float_campaign_flies_the_m4f_composition_and_names_what_cannot(capsys):
    """`rbsteer sweep --real float` builds the composed runner in float (issue 19 section 4); a composition with a
    double-only part, and a design that is not a composition, are refused in one line."""
    short = ["--world", "flight", "--samples", "2", "--t-final", "0.6", "--scheduler", "threads"]
    assert main(["sweep", "--design", "ekf-nmpc-detumble-m4f", "--real", "float", *short]) == 0
    out = capsys.readouterr().out
    assert "ekf-nmpc-detumble-m4f: 2 runs (c)" in out and "the generated C in float" in out, out
    assert main(["sweep", "--design", "ekf-nmpc-detumble", "--real", "float", *short]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nmpc-detumble" in err and "double only" in err, err
    assert main(["sweep", "--design", "fast-steering", "--real", "float", *short]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fast-steering is not a composition" in err, err
    assert COMPOSITIONS["ekf-nmpc-detumble-m4f"]().precisions == ("double", "float")


@pytest.mark.c
def test_the_m4f_compositions_float_loop_is_reported_and_its_contract_asserted(capsys):
    """Its controller's float plans part from the double ones (nmpc-detumble-m4f's own harness reports its float
    loop, not asserts it): the composed loop's distance from the double reference is reported, and the contract
    (codes OK, finite commands) asserted. ekf-fast-steering's float loop keeps its tolerance."""
    assert main(["harness", "--design", "ekf-nmpc-detumble-m4f", "--real", "float"]) == 0
    out = capsys.readouterr().out
    assert "the float loop is reported, not asserted" in out and "(reported)" in out and "codes but OK 0" in out, out
    assert main(["harness", "--design", "ekf-fast-steering", "--real", "float"]) == 0
    out = capsys.readouterr().out
    assert "(tol 0.0001)" in out and "reported, not asserted" not in out, out

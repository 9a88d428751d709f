"""nmpc-reorient (issue 20 §4): Betts' 150-degree rest-to-rest slew with two torques, within 1.10 times the
two-torque minimum time, held at an attitude error below 0.1 degree; the settle groups that say so; its C."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design.attitude import ATTITUDE_SETTLE, attitude_error_deg
from design.claim import FAILS, HOLDS
from design.errors import DesignError
from design.library import builtin
from design.nmpc import Settle, settled_mask
from design.nmpc_claims import closed_loop_time_claim, fallback_proof, nmpc_claims
from rbsteer.cli import main
from rbsteer.mintime import min_time

#: The two-torque minimum time of the slew to exact rest: 34.30 s by an independent multiple-shooting computation
#: (issue 20 §4); `rbsteer mintime --plant rigid-body-attitude` gives 34.3004 s at 50 intervals, 34.3003 s at 200.
T_MIN_INDEPENDENT = 34.30


@pytest.fixture(scope="module")
def reorient():
    return builtin("nmpc-reorient")


@pytest.fixture(scope="module")
def claims(reorient):
    """Its claims, decided once for the module (seven closed loops of 60 s)."""
    return {c.id: c for c in nmpc_claims(reorient)}


def test_the_settle_groups_decide_arrival_per_group():
    groups = (Settle(3, 1e-3, "a"), Settle(2, 1e-2, "b"))
    xs = [[0, 0, 9e-4, 0, 9e-3], [0, 0, 1.1e-3, 0, 0], [0, 0, 0, 0, 1.1e-2], [math.nan] * 5]
    assert list(settled_mask(groups, xs)) == [True, False, False, False]
    # the attitude's first group is exactly the pointing error: 4 atan|s| < 0.1 degree
    edge = ATTITUDE_SETTLE[0].tol
    assert attitude_error_deg(edge) == pytest.approx(0.1, rel=1e-12)
    s = np.array([[edge * 0.999, 0, 0, 0, 0, 0], [edge * 1.001, 0, 0, 0, 0, 0]])
    assert list(settled_mask(ATTITUDE_SETTLE, s)) == [True, False]


def test_settle_groups_that_do_not_cover_the_state_are_refused(reorient):
    with pytest.raises(DesignError, match="add up to the plant's 6 states"):
        dataclasses.replace(reorient, settle=(Settle(3, 1e-3, "x"),))
    with pytest.raises(DesignError, match="finite tolerance > 0"):
        dataclasses.replace(reorient, settle=(Settle(3, 0.0, "s"), Settle(3, 1e-3, "x")))


def test_the_slew_is_done_within_1_10_of_the_two_torque_minimum_time(reorient, claims):
    t_min = min_time(reorient.plant, reorient.x0, 50.0, intervals=50).t_min
    assert t_min == pytest.approx(T_MIN_INDEPENDENT, abs=0.01)
    claim = claims["closed-loop-time"]
    assert claim.verdict == HOLDS, claim.evidence
    t_s = float(claim.figure.split("t_s = ")[1].split(" s")[0])
    assert t_s <= 1.10 * t_min, (t_s, t_min)
    assert "attitude error < 0.1 deg and |x| < 1e-3 rad/s" in claim.statement


def test_the_pointing_group_fails_a_slew_that_drifts_where_the_state_norm_passes(reorient):
    """A terminal weight of 3e4 leaves the plan an end error it does not pay to remove: the body drifts to 0.21
    degree while |x| stays below 1e-3 from 47.2 s (the detumble's test would pass it); the attitude's own group
    fails it. (1e6 drifted to 0.2 degree while an ended plan's shift took its stale last input; holding its
    first, refined one, 1e6 ends within 0.006 degree.)"""
    rho = dataclasses.replace(next(g for g in reorient.gains if g.name == "rho"), default=3e4)
    weak = dataclasses.replace(reorient, gains=tuple(rho if g.name == "rho" else g for g in reorient.gains))
    from design.rti import closed_loop, lower_nmpc

    run = closed_loop(lower_nmpc(weak), weak.x0, weak.t_final)  # the claim's first start
    assert run.settle_time(1e-3) is not None and run.settle_time(weak.settle) is None
    assert attitude_error_deg(np.linalg.norm(run.x[-1][:3])) > 0.1


def test_a_slew_too_short_to_finish_fails(reorient):
    short = dataclasses.replace(reorient, t_final=30.0)
    assert closed_loop_time_claim(short).verdict == FAILS


def test_the_attitude_fallback_is_proved_and_a_wrong_one_fails(reorient):
    holds, proof = fallback_proof(reorient)
    assert holds is True, proof
    wrong = dataclasses.replace(reorient.fallback, outputs=lambda x, q: (x[0], x[1]))  # the attitude, not the rates
    holds, proof = fallback_proof(dataclasses.replace(reorient, fallback=wrong))
    assert holds is False and "is not the power of the inputs" in proof


def test_every_claim_of_the_builtin_holds(claims):
    verdicts = {cid: c.verdict for cid, c in claims.items()}
    assert verdicts == {"torque-bound": HOLDS, "closed-loop-time": HOLDS, "no-spin-up": HOLDS}, verdicts


def test_simulate_plots_the_attitude_error_rates_and_torques(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    assert main(["simulate", "--design", "nmpc-reorient", "--plot", str(png), "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert "attitude error < 0.1 deg and |x| < 1e-3 rad/s from then to the end: at t = 34.4 s" in out
    head = csv.read_text().splitlines()[0].split(",")
    assert "attitude error [deg]" in head and "tau2 [N m]" in head
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    err = data[:, head.index("attitude error [deg]")]
    assert err[0] == pytest.approx(150.0) and err[-1] < 0.1
    assert png.stat().st_size > 10_000


def test_the_bench_sets_the_detumble_world_apart_from_the_slew():
    """The 500 N m row and the soak are the rates' flight world: they serve the designs on the rate plant, which
    the bench finds by that plant's own name, and not the slew (whose replay draws starts of its own)."""
    from rbsteer.nmpc_bench import RATE_PLANT, REPLAY_SPREAD, TARGET_RATIO

    assert [n for n in ("nmpc-detumble", "nmpc-detumble-m4f", "nmpc-reorient")
            if builtin(n).plant.name == RATE_PLANT] == ["nmpc-detumble", "nmpc-detumble-m4f"]
    assert len(REPLAY_SPREAD[builtin("nmpc-reorient").plant.name]) == 6
    assert TARGET_RATIO["nmpc-reorient"] == 1.10

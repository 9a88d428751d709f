"""harness.nmpc_qp_solvers: the NMPC's QPs through CasADi's QP plugins side by side (issue 19 §2)."""

from __future__ import annotations

import dataclasses

import pytest

from design.library import builtin
from design.rti import lower_nmpc, qp_conditioning
from harness.nmpc_qp_solvers import SOLVERS, compare, format_compare, format_sweep, main, projection_sweep


@pytest.fixture(scope="module")
def small():
    return builtin("nmpc-detumble-m4f")


@pytest.fixture(scope="module")
def reference_run(small):
    return compare(small, starts=1)


def test_qrqp_through_the_comparison_counts_what_the_reference_projects(small):
    """The comparison's qrqp is a qrqp reference's (the same options and warm starts): on the reference run of the
    design solved by qrqp, its answers outside the box are the ones `qp_conditioning` counts as projected."""
    with_qrqp = dataclasses.replace(small, qp_solver="qrqp")
    c = qp_conditioning(lower_nmpc(with_qrqp))
    run = compare(with_qrqp, starts=1, solvers=("qrqp",))
    q = run["solvers"]["qrqp"]
    assert q["qps"] == c["qps"] == run["qps"]
    assert q["outside"] == c["projected_cold"] + c["projected_later"] and q["outside"] >= 1


def test_the_designs_daqp_answers_inside_its_box_where_qrqp_does_not(small, reference_run):
    """nmpc-detumble-m4f's own solver: on its reference run DAQP's answers are inside their box to its tolerance,
    and the reference projects none by more than that; CasADi's daqp plugin (the same DAQP 0.5.1) agrees."""
    assert small.qp_solver == "daqp"
    c = qp_conditioning(lower_nmpc(small))
    assert c["refused"] == 0
    daqp = reference_run["solvers"]["daqp"]
    assert daqp["solved"] == daqp["qps"] and daqp["worst_violation"] <= small.qp_tol
    assert reference_run["solvers"]["qrqp"]["outside"] >= 1  # qrqp on the same QPs: answers outside its box


def test_every_solver_answers_every_qp_of_the_reference_run_and_is_reported(reference_run):
    assert set(reference_run["solvers"]) == set(SOLVERS)
    for name, s in reference_run["solvers"].items():
        assert "error" not in s, name
        assert 0 < s["solved"] <= s["qps"] and 0 <= s["outside"] <= s["solved"] and s["wall_median_us"] > 0
        assert s["worst_gap"] >= -1e-9  # no answer better than the best of all
    text = format_compare(reference_run)
    assert all(f"  {name}: solved" in text for name in SOLVERS)


def test_the_command_refuses_a_design_that_is_not_nmpc(capsys):
    assert main(["--design", "smooth-steering"]) == 2
    err = capsys.readouterr().err
    assert "not an NMPC design" in err and err.count("\n") == 1


@pytest.mark.c
def test_a_float_qp_on_the_same_active_set_is_off_by_at_most_n_cond_h_u(small):
    """Issue 19 §3's tolerance: the generated DAQP in float against the double reference, on the reference run."""
    from harness.qp_replay import FLOAT_UNIT, float_agreement

    r = float_agreement(small)
    assert r["qps"] == 179 and r["same_active_set"] == r["qps"] and r["outside"] == 0  # DAQP: every QP
    assert 0 < r["worst_ratio"] <= r["n"] and r["worst_rel_error"] <= r["n"] * r["cond_max"] * FLOAT_UNIT
    assert r["cond_max"] <= 9001.5  # the whitened form's bound 1 + (rho + eps) / mu


def test_float_agreement_refuses_a_design_not_validated_in_float():
    from design.errors import RbsteerError
    from harness.qp_replay import float_agreement

    with pytest.raises(RbsteerError, match="not validated in float"):
        float_agreement(builtin("nmpc-detumble"))


def test_the_sweep_counts_qrqps_answers_outside_their_box_in_the_flight_world(small):
    r = projection_sweep(small, runs=2, seconds=20.0)
    assert r["runs"] == 2 and r["qps"] >= 2 * 100  # at least a QP a sample
    assert 0 <= r["projected_cold"] + r["projected_later"] <= r["qps"] - r["refused"]
    assert r["runs_with_one"] <= 2 and (r["worst_violation"] > 1e-9) == (r["runs_with_one"] > 0)
    assert format_sweep(r).startswith(f"{small.name}: 2 closed loops of the flight world (20 s)")

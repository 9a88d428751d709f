"""The sampling rules of the static closed-form laws (issue 22 section 2): derived exactly, decided alike in Python
and C, refused by step with RBSTEER_ERR_DT after the parameters, and tight where the linearisation says.

fast-steering at dt = 1 ms settled with c = 1.5 and not with c = 2.5: its sampled loop's Jacobian at rest has the
eigenvalue 1 - dt c / eps^(1/3), below -1 past c dt = 2 eps^(1/3). Every step returned RBSTEER_OK.
"""

import dataclasses
import math

import numpy as np
import pytest
from test_fuzz import needs_libfuzzer
from test_harness_catches import _with_template

from codegen.api import CODE
from design.checks import sampling
from design.checks.dt_rules import DtRule, dt_rules
from design.claim import FAILS, HOLDS, UNDECIDED
from design.ledger import decide
from design.library import ALL, builtin
from harness.fuzz import fuzz_design
from harness.run import run_harness
from harness.vectors import build_vectors
from rbsteer.cli import main

FAST, SMOOTH = builtin("fast-steering"), builtin("smooth-steering")


def _gains(d, **values):
    return dataclasses.replace(d, gains=tuple(dataclasses.replace(g, default=values.get(g.name, g.default))
                                              for g in d.gains))


def _values(d):
    return dict(zip(d.vector_names, d.vector_defaults))


def test_a_rule_reads_decides_and_renders_with_the_same_products():
    r = DtRule(3, (("c", 3),), (("eps", 1),), 8.0, "dt < 2 eps^(1/3) / c")
    assert r.text() == "c^3 dt^3 < 8 eps"
    assert r.c_condition({"c": 5, "eps": 6}) == "(dt * dt * dt * v[5] * v[5] * v[5]) < ((rbsteer_real)8 * v[6])"
    v = {"c": 0.2, "eps": 1e-9}
    assert math.isclose(r.dt_max(v), 0.01, rel_tol=1e-12)
    assert r.holds(v, 0.0099) and not r.holds(v, 0.0101) and not r.holds(v, math.nan)
    assert not r.holds(v, 1e200)  # the cube overflows to inf: refused, as in C
    assert not r.holds(dict(v, eps=math.nan), 1e-3)
    with pytest.raises(ValueError, match="power of dt"):
        DtRule(0, (), (), 2.0, "")
    with pytest.raises(ValueError, match="constant is finite and > 0"):
        DtRule(1, (("c", 1),), (), -2.0, "")


def test_the_static_laws_rules_are_derived_from_their_jacobian_at_rest():
    fast, smooth = dt_rules(FAST), dt_rules(SMOOTH)
    assert [(r.edge, r.text()) for r in fast.rules] == [("dt < 2 eps^(1/3) / c", "c^3 dt^3 < 8 eps")]
    assert [(r.edge, r.text()) for r in smooth.rules] == [("dt < 2 / c1", "c1 dt < 2"), ("dt < 2 / c2", "c2 dt < 2")]
    assert sorted(map(str, smooth.eigenvalues)) == ["-c1", "-c2", "0"]
    assert [r.dt_max(_values(SMOOTH)) for r in smooth.rules] == [2.0, 2.0]
    for name in ALL:  # the laws with controller states get none, and say why
        d = builtin(name)
        if getattr(d, "xi_names", ()) and hasattr(d, "errors"):
            res = dt_rules(d)
            assert not res.rules and "controller states" in res.reason, name


def test_the_claim_holds_for_the_static_laws_and_is_undecided_with_controller_states():
    for d in (FAST, SMOOTH):
        c = decide("dt-rule", d)
        assert c.verdict == HOLDS and "I + dt J" in c.evidence and "necessary" in c.evidence, c.evidence
    assert FAST.claims[-1] == SMOOTH.claims[-1] == "dt-rule"
    assert decide("dt-rule", builtin("paper-known")).verdict == UNDECIDED


def test_a_law_that_pushes_fails_the_claim():
    """Built to fail: u1 = +c1 e1 makes the eigenvalue +c1, so no dt keeps rest stable."""
    def pushing(x, xi, p):
        u1, u2 = SMOOTH.control(x, xi, p)
        return (u1 + 2 * p["c1"] * (x[0] - x[2]), u2)

    bad = dataclasses.replace(SMOOTH, name="pushing", control=pushing)
    res = dt_rules(bad)
    assert res.unstable and "c1" in res.unstable and not res.rules
    assert decide("dt-rule", bad).verdict == FAILS


def test_an_eigenvalue_that_is_not_a_monomial_is_not_made_a_rule():
    """u1 with -(c1 + k) e1: the eigenvalue -(c1 + k) is a sum, which the rule form cannot write."""
    def summed(x, xi, p):
        u1, u2 = SMOOTH.control(x, xi, p)
        return (u1 - p["k"] * (x[0] - x[2]), u2)

    res = dt_rules(dataclasses.replace(SMOOTH, name="summed", control=summed))
    assert not res.rules and "not a monomial" in res.reason


def _peak_after(d, dt, x0, samples):
    parts = sampling._parts(d)
    _, xs = sampling._run(d, parts, dt, samples * dt, np.array(x0, float).reshape(-1, 1))
    end = np.abs(xs[:, -1])
    return float(np.max(end)) if np.all(np.isfinite(end)) else math.inf  # non-finite: it ran away


@pytest.mark.parametrize("d, x0", [(FAST, (1e-4, -1e-4, 0.0)), (SMOOTH, (1e-4, -1e-4, 0.0))])
def test_the_rule_is_tight_near_rest(d, x0):
    """Just inside the edge the sampled loop contracts towards rest over 300 samples (x3's mode is slow: a zero
    eigenvalue); just past it the same start moves away (measured: fast-steering ends 13x further, smooth-steering
    runs to a non-finite state)."""
    edge = min(r.dt_max(_values(d)) for r in d.sampling_rules)
    start = max(abs(v) for v in x0)
    assert _peak_after(d, 0.9 * edge, x0, 300) < 0.5 * start
    assert _peak_after(d, 1.1 * edge, x0, 300) > 5 * start


def test_the_expected_codes_refuse_dt_past_the_rule_after_the_parameters():
    from codegen.lowering import lower

    recs = build_vectors(lower(FAST), "double", n_random=0)
    by_note = {}
    for r in recs:
        by_note.setdefault(r.note, []).append(r.rc)
    assert by_note["dt at 0.999 of a sampling rule's edge"] == [CODE["OK"]]
    assert by_note["dt at 1.001 of a sampling rule's edge"] == [CODE["ERR_DT"]]
    assert set(by_note["dt past a sampling rule, bad parameters"]) == {CODE["ERR_PARAM"]}


def test_simulate_refuses_a_dt_the_step_refuses_in_one_line(capsys):
    assert main(["simulate", "--design", "fast-steering", "--mode", "sampled", "--gains", "c=2.5",
                 "--t-final", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "dt < 2 eps^(1/3) / c" in err and "RBSTEER_ERR_DT" in err, err
    assert main(["simulate", "--design", "fast-steering", "--mode", "sampled", "--gains", "c=1.5",
                 "--t-final", "0.1"]) == 0


def test_the_header_states_the_rule_and_dt_check(tmp_path):
    from codegen.generate import generate

    generate([FAST], tmp_path)
    header = (tmp_path / "rbs_fast_steering.h").read_text()
    assert "Sampling rule of step's dt" in header and "c^3 dt^3 < 8 eps" in header
    assert "int rbs_fast_steering_dt_check(const rbs_fast_steering_params *params, rbsteer_real dt);" in header


RULE_CHECK = "{% if dt_rules %}\n    if ({{ dt_checked_when }}(dt_allowed(v, dt) == 0)) {\n"


@pytest.mark.c
def test_a_step_without_the_rule_fails_the_harness(monkeypatch):
    _with_template(monkeypatch, lambda s: s.replace("(dt_allowed(v, dt) == 0)", "(dt_allowed(v, dt) == 2)")
                   .replace("(dt_allowed(v, dt) != 0)", "(dt_allowed(v, dt) != 2)"), "contract.c.j2")
    _with_template(monkeypatch, lambda s: s.replace("(dt_allowed(v, dt) != 0)", "(dt_allowed(v, dt) != 2)"),
                   "design.c.j2")
    res = run_harness(FAST, "double", n_random=20, steps=50)
    assert not res.ok
    assert "return code 0, expected 3" in res.modes[0].output, res.modes[0].output[:2000]  # OK for ERR_DT


@needs_libfuzzer
@pytest.mark.c
def test_the_oracle_catches_the_rule_checked_before_the_parameters(monkeypatch, tmp_path):
    """The rule moved before the parameter check: NaN parameters then break the rule first (RBSTEER_ERR_DT where the
    order says RBSTEER_ERR_PARAM)."""
    param = "    if (params_valid(v) == 0) {\n        return RBSTEER_ERR_PARAM;\n    }\n"
    rule = RULE_CHECK + "        return RBSTEER_ERR_DT;\n    }\n{% endif %}\n"

    def swap(s):
        assert param + rule in s
        return s.replace(param + rule, rule + param)

    _with_template(monkeypatch, swap, "contract.c.j2")
    res = fuzz_design(FAST, tmp_path, runs=200_000, seconds=60)
    assert not res.ok and "documented order" in res.violation, res.violation

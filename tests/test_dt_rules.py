"""The sampling rules of the closed-form laws (issue 22 section 2), static or with controller states: derived
exactly, decided alike in Python and C, refused by step with RBSTEER_ERR_DT after the parameters, and tight where
the linearisation says.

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
from design.library import builtin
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


KNOWN, ROBUST, ADAPTIVE = builtin("paper-known"), builtin("paper-adaptive-robust"), builtin("adaptive-steering")
STATEFUL = (KNOWN, builtin("paper-adaptive"), ROBUST, ADAPTIVE)


def test_the_laws_with_controller_states_get_their_rules_from_the_sampled_map():
    """The paper's loop at rest, its xi advanced by RK4: one quartic factor, in dt alone; sigma's leakage adds RK4's
    real stability interval, sigma dt < 2.785...; adaptive-steering's estimates are a family of rest states (z - 1)
    and its rules are smooth-steering's. Euler gives other edges: the rules follow the step's integrator."""
    known = dt_rules(KNOWN)
    assert [(r.edge, r.lhs, r.rhs, r.q) for r in known.rules] == [("dt < 0.203156", (), (), 1)]
    assert [r.edge for r in dt_rules(builtin("paper-adaptive")).rules] == ["dt < 0.203156"]
    assert [(r.edge, r.text()) for r in dt_rules(ROBUST).rules] == [
        ("dt < 2.78529 / sigma", "sigma dt < 2.7852933406829834"), ("dt < 0.203156", "dt < 0.20315620303153992")]
    assert [(r.edge, r.text()) for r in dt_rules(ADAPTIVE).rules] == [("dt < 2 / c1", "c1 dt < 2"),
                                                                     ("dt < 2 / c2", "c2 dt < 2")]
    assert [r.edge for r in dt_rules(KNOWN, "euler").rules] == ["dt < 0.271286"]
    assert [r.edge for r in dt_rules(ROBUST, "euler").rules] == ["dt < 2 / sigma", "dt < 0.271286"]
    with pytest.raises(ValueError, match="unknown integrator"):
        dt_rules(KNOWN, "midpoint")


def test_an_irrational_edge_is_the_largest_float_below_it():
    """RK4's real stability edge is the root of h^3 - 4 h^2 + 12 h - 24 (R(-h) = 1): the rule's constant is the
    float32 just below it, so float and double builds decide one rule and neither admits the edge."""
    import sympy as sp

    h = sp.Symbol("h")
    exact = sp.real_roots(sp.Poly(h**3 - 4 * h**2 + 12 * h - 24, h))[0]
    (sig,) = [r for r in dt_rules(ROBUST).rules if r.lhs]
    assert sp.Rational(sig.const) < exact
    assert float(np.float32(sig.const)) == sig.const
    assert sp.Rational(float(np.nextafter(np.float32(sig.const), np.float32(3)))) > exact


def _sampled_jacobian_moduli(d, dt, method="rk4"):
    """|eigenvalues| of the sampled map's Jacobian at rest, by CasADi: the plant by the simulation's RK4 substeps
    with the law's torque held, xi by the step's integrator (`codegen.lowering.step`, as the C advances it, with x
    held): an independent check of the exact edges."""
    import casadi as ca

    from codegen.lowering import step

    law, sub, _ = sampling._parts(d)
    nx, nxi = d.plant.nx, len(d.xi_names)
    s = ca.SX.sym("s", nx + nxi)
    x, xi = [s[i] for i in range(nx)], [s[nx + i] for i in range(nxi)]
    u, _ = law(s)
    n_sub = 50
    X = s[:nx]
    for _ in range(n_sub):
        X = sub(X, u, dt / n_sub)
    pv = dict(zip(d.vector_names, d.vector_defaults))
    _, xi_next = step(d, x, xi, [pv[n] for n in d.vector_names], dt, method) if nxi else (None, ())
    nxt = ca.vertcat(X, *xi_next)
    jac = ca.Function("sampled_jacobian", [s], [ca.jacobian(nxt, s)])
    return np.abs(np.linalg.eigvals(np.array(jac([0.0] * (nx + nxi)))))


#: Each rule of each law with controller states made the binding one by its gains: sigma = 20 puts RK4's
#: sigma dt < 2.785 at 0.139 s, inside the paper's 0.203 s; c2 = 3 puts adaptive-steering's 2 / c2 first.
BINDING = [(KNOWN, {}), (builtin("paper-adaptive"), {}), (ROBUST, {}), (ROBUST, {"sigma": 20.0}),
           (ADAPTIVE, {}), (ADAPTIVE, {"c2": 3.0})]


@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("d, gains", BINDING, ids=lambda v: getattr(v, "name", None) or str(v))
def test_every_stateful_edge_agrees_with_the_simulations_jacobian(d, gains, method):
    d = _gains(d, **gains)
    values = _values(d)
    binding = min(d.sampling_rules(method), key=lambda r: r.dt_max(values))
    edge = binding.dt_max(values)
    assert max(_sampled_jacobian_moduli(d, 0.999 * edge, method)) <= 1 + 1e-9, binding.edge
    assert max(_sampled_jacobian_moduli(d, 1.001 * edge, method)) > 1 + 1e-6, binding.edge


def test_the_claim_holds_for_every_closed_form_law():
    for d in (FAST, SMOOTH) + STATEFUL:
        c = decide("dt-rule", d)
        assert c.verdict == HOLDS and "necessary" in c.evidence, (d.name, c.evidence)
        assert d.claims[-1] == "dt-rule", d.name
    assert "I + dt J" in decide("dt-rule", FAST).evidence
    assert "characteristic polynomial" in decide("dt-rule", KNOWN).evidence


def test_an_update_that_pushes_fails_the_claim():
    """Built to fail: theta_tilde' with +3 theta_tilde instead of -theta_tilde: a root outside the unit circle
    for every dt."""
    def pushing(x, xi, p):
        eta_dot, tt_dot = KNOWN.update(x, xi, p)
        return (eta_dot, tt_dot + 4 * xi[1])

    bad = dataclasses.replace(KNOWN, name="pushing-update", update=pushing)
    res = dt_rules(bad)
    assert res.unstable and not res.rules and "for any h > 0" in res.unstable
    assert decide("dt-rule", bad).verdict == FAILS


def test_a_factor_that_is_not_one_monomial_in_dt_is_not_made_a_rule():
    """u2 with -(c2 + c1) x2: the factor z - 1 + dt (c1 + c2) is not a polynomial in dt times one monomial."""
    def summed(x, xi, p):
        u1, u2 = ADAPTIVE.control(x, xi, p)
        return (u1, u2 - p["c1"] * x[1])

    res = dt_rules(dataclasses.replace(ADAPTIVE, name="summed-adaptive", control=summed))
    assert not res.rules and "one monomial" in res.reason
    assert decide("dt-rule", dataclasses.replace(ADAPTIVE, name="summed-adaptive", control=summed)).verdict == \
        UNDECIDED


def test_gain_ratios_and_fractional_powers_give_rules_with_controller_states():
    """u1 / c2 makes the eigenvalue -c1 / c2 (a ratio: dt < 2 c2 / c1); u1 / k^(1/3) makes -c1 / k^(1/3), written
    with integer powers as fast-steering's is."""
    from design.library.fast_steering import root

    def ratio(x, xi, p):
        u1, u2 = ADAPTIVE.control(x, xi, p)
        return (u1 / p["c2"], u2)

    def cube(x, xi, p):
        u1, u2 = ADAPTIVE.control(x, xi, p)
        return (u1 / root(p["k"], 3), u2)

    rules = {r.edge: r.text() for r in dt_rules(dataclasses.replace(ADAPTIVE, name="ratio", control=ratio)).rules}
    assert rules == {"dt < 2 / c2": "c2 dt < 2", "dt < 2 c2 / c1": "c1 dt < 2 c2"}
    rules = {r.edge: r.text() for r in dt_rules(dataclasses.replace(ADAPTIVE, name="cube", control=cube)).rules}
    assert rules == {"dt < 2 / c2": "c2 dt < 2", "dt < 2 k^(1/3) / c1": "c1^3 dt^3 < 8 k"}


def test_the_stable_set_of_a_factor_is_decided_on_every_interval():
    """The cases the derivation must tell apart, on factors written in h: an edge; stable for every h; stable for
    no h; unstable near 0 but stable on (1, 2), which is not a rule from 0 (not 'unstable for every dt'); a root on
    the unit circle for every h (the resultant is 0)."""
    import sympy as sp

    from design.checks.dt_rules import _stable_interval

    z, h = sp.symbols("z h")
    assert _stable_interval(z - 1 + h, z, h) == ("edge", 2)
    assert _stable_interval(z - sp.Rational(1, 2), z, h) == ("always", None)
    assert _stable_interval(z - 1 - h, z, h)[0] == "never"
    assert _stable_interval(sp.expand(z - 1 - h + h**2), z, h)[0] == "split"
    assert _stable_interval(z + 1, z, h)[0] == "marginal"
    assert _stable_interval(z**2 + h * z + 1, z, h)[0] == "marginal"


def test_a_constant_that_is_not_a_float_is_the_one_just_below():
    import sympy as sp

    from design.checks.dt_rules import _float32_below

    third = _float32_below(sp.Rational(1, 3))
    assert sp.Rational(third) < sp.Rational(1, 3) and float(np.float32(third)) == third
    assert sp.Rational(float(np.nextafter(np.float32(third), np.float32(1)))) > sp.Rational(1, 3)
    assert _float32_below(sp.Integer(2)) == 2.0 and _float32_below(sp.Rational(1, 4)) == 0.25


def test_a_jacobian_that_depends_on_the_estimates_at_rest_gives_no_rule():
    """u1 with -J12_hat x1: at the rest states (x = 0, every estimate) the gain on x1 is the estimate itself."""
    def estimated(x, xi, p):
        u1, u2 = ADAPTIVE.control(x, xi, p)
        return (u1 - xi[3] * x[0], u2)

    res = dt_rules(dataclasses.replace(ADAPTIVE, name="estimated-gain", control=estimated))
    assert not res.rules and "depends on the controller state" in res.reason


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


@pytest.mark.parametrize("d, x0", [(FAST, (1e-4, -1e-4, 0.0)), (SMOOTH, (1e-4, -1e-4, 0.0)),
                                   (KNOWN, (1e-4, -1e-4, 0.0, 0.0, 0.0))], ids=lambda v: getattr(v, "name", ""))
def test_the_rule_is_tight_near_rest(d, x0):
    """Just inside the edge the sampled loop contracts towards rest over 300 samples (x3's mode is slow: a zero
    eigenvalue); just past it the same start moves away (measured: fast-steering ends 13x further, smooth-steering
    runs to a non-finite state, paper-known ends 20x further)."""
    edge = min(r.dt_max(_values(d)) for r in d.sampling_rules())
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


def test_the_rules_are_kept_in_the_cache_folder_and_a_bad_entry_is_derived_again(tmp_path, monkeypatch):
    """The derivation takes seconds with controller states; the generator, harness and simulate read its rules
    from rbsteer's cache folder, keyed like the verdicts. An entry that does not parse, or holds another key, is
    never trusted."""
    import json

    from design.checks.dt_rules import known_dt_rules

    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path))
    expected = dt_rules(ROBUST).rules
    known_dt_rules.cache_clear()
    assert known_dt_rules(ROBUST).rules == expected
    (entry,) = tmp_path.glob("*.json")
    data = json.loads(entry.read_text())
    assert data["rules"][0][4] == "dt < 2.78529 / sigma"
    entry.write_text(json.dumps(dict(data, key="another", rules=[[1, [], [], 99.0, "dt < 99"]])))
    known_dt_rules.cache_clear()
    assert known_dt_rules(ROBUST).rules == expected  # another key: derived again, and written back whole
    entry.write_text("{not json")
    known_dt_rules.cache_clear()
    assert known_dt_rules(ROBUST).rules == expected
    assert json.loads(entry.read_text())["key"] == data["key"]
    known_dt_rules.cache_clear()

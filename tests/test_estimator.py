"""The estimator kind: the value, its projection, its reference filter, and each claim failing on an estimator built
to fail it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp

from design.ekf import EkfReference, lower_ekf
from design.errors import DesignError
from design.estimator import Ekf, Estimated, Projection
from design.estimator_claims import chi2_band, consistency_claim, observability_claim
from design.kind import ControllerKind
from design.library.ekf_rigid_body import COUPLING_LIMIT, GAINS, coupling_projection, make
from design.rigid_body import coupling
from design.spec import Gain


@pytest.fixture(scope="module")
def ekf():
    return make()


def _moment(n):
    return Estimated(n, lambda p, n=n: p[n], n, "kg m^2", q="q_j", p0="p0_j", scaled=True)


def moments_from_commands():
    """An estimator of the three moments fed the commands u = tau / j: the couplings are ratios, so nothing fixes
    the moments' scale."""
    free = Projection("no constraint", lambda e: (), lambda e: dict(e))
    return Ekf(name="ekf-moments-from-commands", description="the moments from gyros and commands",
               estimated=tuple(_moment(n) for n in ("j1", "j2", "j3")),
               gains=(Gain("r", 1e-6), Gain("q_x", 1e-10), Gain("q_j", 1e-9), Gain("p0_j", 1e-2)),
               projection=free, inputs="commands", claims=("observability",))


def test_the_builtin_is_a_kind_with_its_sizes_and_rules(ekf):
    assert isinstance(ekf, ControllerKind) and ekf.claims == ("observability", "estimator-consistency")
    assert ekf.state_names == ("x1", "x2", "x3", "J23", "J31", "J12", "b1", "b2") and ekf.nz == 8
    assert ekf.vector_names[:3] == ("j1", "j2", "j3") and ekf.precisions == ("double", "float")
    assert ekf.vector_valid(ekf.vector_defaults)
    bad = list(ekf.vector_defaults)
    bad[ekf.vector_names.index("r")] = 0.0  # a variance must be > 0
    assert not ekf.vector_valid(bad)


def test_a_malformed_estimator_is_refused_naming_the_problem(ekf):
    with pytest.raises(DesignError, match=r"has the gains .* got"):
        dataclasses.replace(ekf, gains=GAINS[:-1])
    with pytest.raises(DesignError, match="neither an input's gain nor a parameter"):
        dataclasses.replace(ekf, estimated=(Estimated("J99", lambda p: 0, "", "1", q="q_J", p0="p0_J"),))
    with pytest.raises(DesignError, match="gain of input 'tau3'"):
        dataclasses.replace(ekf, estimated=(Estimated("b3", lambda p: 0, "", "1", q="q_b", p0="p0_b",
                                                      input="tau3"),))
    with pytest.raises(DesignError, match="claims from"):
        dataclasses.replace(ekf, claims=("estimator-consistency",))


def test_the_model_is_the_plant_with_the_estimates_in_place(ekf):
    """At the nominal values the model is the plant's dynamics with the physical torques, for any x and tau."""
    p = list(ekf.vector_defaults)
    x, tau = [0.3, -0.2, 0.7], [12.0, -7.0]
    j = ekf.plant.numeric_values
    got = ekf.model(x, tau, ekf.nominal(p), p)
    pl = ekf.plant
    want = pl.dynamics(x, pl.normalised(tau, pl.evaluate(j)), pl.evaluate(j))
    assert np.allclose(got, want, rtol=1e-15, atol=0)


def test_the_projection_lands_on_the_physical_set_and_keeps_its_points():
    proj = coupling_projection()
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = dict(zip(("J23", "J31", "J12", "b1", "b2"), rng.uniform(-1.5, 1.5, 5)))
        out = proj.project(e)
        J = [out[n] for n in ("J23", "J31", "J12")]
        assert abs(proj.constraints(out)[0]) < 1e-14 and all(abs(v) < 1 for v in J)
        assert out["b1"] >= 0.01 and out["b2"] >= 0.01
        again = proj.project(out)  # atanh near |J| = 1 magnifies rounding by 1 / (1 - J^2), up to 5e5
        assert all(abs(again[n] - out[n]) < 1e-9 for n in out)
    body = dict(zip(("J23", "J31", "J12"), coupling(900.0, 800.0, 600.0)), b1=1.0, b2=1.0)
    assert all(abs(proj.project(body)[n] - body[n]) < 1e-15 for n in body)
    assert abs(proj.project({"J23": 5.0, "J31": 0.0, "J12": 0.0, "b1": 1, "b2": 1})["J23"]) < COUPLING_LIMIT


def test_the_reference_filter_identifies_a_body_it_was_not_told(ekf):
    """A body 4% heavier on axis 1, 3% lighter on 2, 2% heavier on 3, excited by torques: within 5 s every
    estimate is within four of its standard deviations of the truth, and the couplings within 1e-3."""
    low = lower_ekf(ekf)
    ref = EkfReference(low)
    p = np.asarray(ekf.vector_defaults, float)
    j = (900 * 1.04, 800 * 0.97, 600 * 1.02)
    true = np.array([*coupling(*j), 1 / j[0], 1 / j[1]])
    z = np.array([0.5, 0.5, 0.5, *true[:3], true[3] * 900, true[4] * 800])
    rng, tau, state, dt = np.random.default_rng(0), np.zeros(2), ref.init(), 1e-3
    for k in range(5000):
        out, state = ref.step(state, z[:3] + 1e-3 * rng.standard_normal(3), tau, p, dt)
        tau = 20 * np.array([math.sin(2 * math.pi * k * dt / 1.3), math.sin(2 * math.pi * k * dt / 0.7)])
        z = np.asarray(ekf.discrete(list(z), list(tau), list(p), dt), float)
    theta, sd = out[3:8], np.sqrt(out[11:])
    assert np.all(np.abs(theta - true) <= 4 * sd), (theta, true, sd)
    assert np.all(np.abs(theta[:3] - true[:3]) < 1e-3)
    P = state["P"].reshape(8, 8)
    assert np.array_equal(P, P.T) and np.all(np.linalg.eigvalsh(P) > 0)


def test_observability_holds_where_every_rate_is_nonzero(ekf):
    c = observability_claim(ekf)
    assert c.verdict == "holds-if" and c.kind == "exact"
    assert c.condition == "x1 != 0 and x2 != 0 and x3 != 0"
    assert "determinant -x1**2*x2**2*x3**2/(j1*j2)" in c.evidence


def test_observability_fails_for_moments_fed_the_commands():
    """Fed u = tau / j, the model sees the moments only through the couplings, ratios: the scale is lost."""
    c = observability_claim(moments_from_commands())
    assert c.verdict == "fails" and c.kind == "exact"
    assert "rank 5 of 6" in c.evidence
    (v,) = [sp.sympify(s) for s in [c.evidence.split("V = ")[1].split(" in (")[0]]]
    j1, j2, j3 = sp.symbols("j1 j2 j3")
    ratios = [sp.simplify(a / b) for a, b in zip(v[3:], (j1, j2, j3))]
    assert list(v[:3]) == [0, 0, 0] and len(set(ratios)) == 1  # V is the scaling (0, 0, 0, j1, j2, j3)


def test_chi2_band_matches_known_quantiles():
    lo, hi = chi2_band(100)
    assert abs(lo - 74.2219) < 0.05 and abs(hi - 129.561) < 0.05


def test_consistency_holds_and_fails_for_an_overconfident_filter(ekf):
    c = consistency_claim(ekf)
    assert c.verdict == "holds" and c.kind == "numerical", c.evidence
    told = tuple(dataclasses.replace(g, default=1e-8) if g.name == "r" else g for g in ekf.gains)
    wrong = dataclasses.replace(ekf, name="ekf-overconfident", gains=told)  # told sigma 1e-4, the gyros have 1e-3
    bad = consistency_claim(wrong)
    assert bad.verdict == "fails" and "0 below" in bad.evidence, bad.evidence


@pytest.mark.c
@pytest.mark.parametrize("real", ["double", "float"])
def test_the_generated_c_matches_the_reference_and_keeps_the_contract(ekf, real):
    from harness.estimator import run_estimator_harness

    res = run_estimator_harness(ekf, real)
    assert res.ok, "\n".join(m.output for m in res.modes)
    vectors, api = res.modes
    assert vectors.passed > 2000 and api.passed >= 17


@pytest.mark.c
def test_the_harness_fails_on_a_wrong_step(ekf, monkeypatch):
    """A reference with the gyro variance doubled: the C (built from the right one) is caught on every warm record."""
    import harness.estimator as he
    from design.ekf import EkfReference

    step = EkfReference.step

    def wrong(self, state, y, tau, p, dt):
        q = np.array(p, float)
        q[list(ekf.vector_names).index("r")] *= 2
        return step(self, state, y, tau, q, dt)

    monkeypatch.setattr(EkfReference, "step", wrong)
    res = he.run_estimator_harness(ekf, "double")
    assert not res.ok and res.modes[0].failed > 300


def test_the_closed_loop_commands_refuse_an_estimator_in_one_line(capsys):
    from rbsteer.cli import main

    for argv in (["simulate", "--design", "ekf-rigid-body"], ["robustness", "--design", "ekf-rigid-body"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "estimator" in err, (argv, err)

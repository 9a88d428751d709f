"""The NMPC's monitor and verified fallback (issue 22 §3): the proof, each rule, the C, the claim no-spin-up."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design.errors import DesignError
from design.fallback import Fallback, rigid_body_fallback
from design.library import builtin
from design.nmpc_claims import fallback_proof, no_spin_up_claim
from design.rti import NmpcReference, closed_loop, lower_nmpc

SMALL = "nmpc-detumble-m4f"


@pytest.fixture(scope="module")
def small():
    return builtin(SMALL)


@pytest.fixture(scope="module")
def low(small):
    return lower_nmpc(small)


@pytest.fixture(scope="module")
def warm(small, low):
    ref = NmpcReference(low)
    p = np.asarray(small.vector_defaults, float)
    _, state, _ = ref.step(ref.init(), small.x0, p, small.sample)
    return ref, p, state


# -- the proof ---------------------------------------------------------------------------------------------


def test_the_rigid_bodys_fallback_cannot_raise_its_energy(small):
    holds, evidence = fallback_proof(small)
    assert holds is True and "identity" in evidence and "every body" in evidence


class _Pushing(Fallback):
    """A fallback built to fail: it pushes along the rates instead of against them."""

    def law(self, x, q, tau_max, dt):
        return [-v for v in super().law(x, q, tau_max, dt)]


@pytest.mark.parametrize("fallback, why", [
    (_Pushing(**{f.name: getattr(rigid_body_fallback(), f.name) for f in dataclasses.fields(Fallback)}), "> 0 where"),
    # the storage without the inertia: the gyroscopic terms then do work
    (dataclasses.replace(rigid_body_fallback(), storage=lambda x, q: (x[0] ** 2 + x[1] ** 2 + x[2] ** 2) / 2),
     "is not the power of the inputs"),
    (dataclasses.replace(rigid_body_fallback(), outputs=lambda x, q: (x[0], -x[1])), "is not the power"),
])
def test_no_spin_up_fails_on_a_fallback_built_to_fail_it(small, fallback, why):
    bad = dataclasses.replace(small, fallback=fallback)
    c = no_spin_up_claim(bad)
    assert c.verdict == "fails" and c.kind == "exact" and why in c.evidence


def test_a_rate_gain_that_can_be_negative_leaves_no_spin_up_undecided(small):
    bad = dataclasses.replace(small, fallback=dataclasses.replace(
        rigid_body_fallback(), inertia=lambda q: (q["j1"] - q["j2"], q["j2"])))
    c = no_spin_up_claim(bad)
    assert c.verdict == "undecided" and "not positive" in c.evidence


def test_no_spin_up_fails_when_the_step_does_not_switch_by_its_rule(small, monkeypatch):
    from design import nmpc_claims

    real = nmpc_claims.soak_runs

    def flipped(d, *a, **k):
        out = real(d, *a, **k)
        case, run = out[0]
        run.fallback[len(run.fallback) // 2] = 1 - run.fallback[len(run.fallback) // 2]
        return out

    monkeypatch.setattr(nmpc_claims, "soak_runs", flipped)
    c = nmpc_claims.no_spin_up_claim(small)
    assert c.verdict == "fails" and "the rule says" in c.evidence


@pytest.mark.parametrize("kw, what", [(dict(fraction=0.0), "fraction"), (dict(fraction=1.5), "fraction"),
                                      (dict(refused_samples=0), "refused_samples"),
                                      (dict(energy_ratio=0.5), "energy_ratio"), (dict(rest_time=math.nan), "rest")])
def test_a_fallback_with_unphysical_values_is_refused(kw, what):
    with pytest.raises(DesignError, match=what):
        rigid_body_fallback(**kw)


def test_no_spin_up_needs_a_fallback(small):
    with pytest.raises(DesignError, match="needs a fallback"):
        dataclasses.replace(small, fallback=None, claims=("torque-bound", "no-spin-up"))
    assert "no-spin-up" not in dataclasses.replace(small, fallback=None, claims=None).claims


def _monitor(state, index, value):
    m = np.array(state["monitor"], float)
    m[index] = value
    return dict(state, monitor=m)


def test_a_late_plan_hands_over_sooner_while_it_raises_the_energy(small, warm):
    ref, p, state = warm
    fb, tr_cold = small.fallback, state["monitor"][2]
    elapsed = (fb.harm_deadline_ratio + 0.1) * tr_cold  # past the shorter deadline, within the longer one
    assert elapsed < fb.deadline_ratio * tr_cold - 5
    calm = _monitor(_monitor(state, 3, elapsed), 1, 1e9)  # the energy below its cold value: left alone
    _, _, info = ref.step(calm, small.x0, p, small.sample)
    assert info["fallback"] == 0
    _, _, info = ref.step(_monitor(calm, 1, 1e-3), small.x0, p, small.sample)  # above it: handed over
    assert info["fallback"] == 1


# -- each rule of the monitor, in the reference (the harness holds the C to the same records) ---------------


def test_the_energy_rule_hands_over_and_the_hand_over_is_latched(small, low, warm):
    ref, p, state = warm
    tau, nxt, info = ref.step(_monitor(state, 0, 1e-3), small.x0, p, small.sample)
    assert info["fallback"] == 1 and nxt["fallback"] == 1
    fb, T, dt = small.fallback, p[small.vector_names.index("tau_max")], small.sample
    expect = [-max(-T, min(T, fb.fraction * j * v / dt)) for j, v in zip(p[:2], small.x0[:2])]
    assert np.allclose(tau, expect, rtol=1e-15, atol=0)
    tau2, nxt2, info2 = ref.step(nxt, (0.0, 0.0, 0.3), p, small.sample)  # latched: no QP, the law at rest rates
    assert info2["fallback"] == 1 and info2["taken"] == 0 and np.all(tau2 == 0.0) and nxt2["fallback"] == 1


def test_samples_with_every_qp_refused_hand_over_after_the_stated_count(small, warm):
    ref, p, state = warm
    k = small.fallback.refused_samples
    st = _monitor(state, 0, 1e300)  # so that the energy rule does not decide first
    for i in range(k):
        _, st, info = ref.step(st, (1e10, 0.0, 0.0), p, small.sample)  # every QP refused: the rollout overflows
        assert info["taken"] == 0 and st["refused"] == i + 1
        assert info["fallback"] == (1 if i + 1 == k else 0)


def test_a_plan_past_its_deadline_hands_over_but_not_at_rest(small, warm):
    ref, p, state = warm
    _, _, info = ref.step(_monitor(state, 3, 1e3), small.x0, p, small.sample)  # a thousand seconds late
    assert info["t_remaining"] > small.fallback.rest_time and info["fallback"] == 1
    at_rest = np.zeros_like(state["w"])  # a plan at rest (Tr = 0): one QP moves Tr by at most tr_step
    _, _, info = ref.step(dict(_monitor(state, 3, 1e3), w=at_rest), (1e-4, 0.0, 0.0), p, small.sample)
    assert info["t_remaining"] <= small.fallback.rest_time and info["fallback"] == 0


def test_the_reference_run_never_hands_over(small, low):
    run = closed_loop(low, small.x0, small.t_final)
    assert sum(run.fallback) == 0 and run.settle_time(1e-3) is not None


def test_on_a_body_the_model_gets_wrong_the_monitor_stops_the_spin_up(small, low):
    """j1 < j2 on the body, j1 > j2 in the model: the plan drives x3 the wrong way and the body gains energy;
    the monitor hands over, and the energy then falls."""
    p = np.asarray(small.vector_defaults, float)
    body = p[:3] * np.array([0.9, 1.1, 1.0])
    x0 = (0.2, -0.6, 0.9)
    plain = lower_nmpc(dataclasses.replace(small, fallback=None, claims=None))

    def energy(run):
        return 0.5 * (run.x ** 2 @ body)

    e_plain = energy(closed_loop(plain, x0, 40.0, true_params=body))
    run = closed_loop(low, x0, 40.0, true_params=body)
    e = energy(run)
    first = run.fallback.index(1)
    assert e_plain[-1] > e_plain[0]  # without the monitor, the body ends faster than it started
    assert e[-1] < e[first] and e[-1] < e[0]

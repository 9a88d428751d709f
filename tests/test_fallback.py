"""The NMPC's monitor and verified fallback (issue 22 §3): the proof, each rule, the C, the claim no-spin-up."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design.errors import DesignError
from design.fallback import RIGID_BODY_COUPLING, Fallback, rigid_body_fallback
from design.library import builtin
from design.nmpc_claims import fallback_proof, no_spin_up_claim
from design.rti import NmpcReference, closed_loop, lower_nmpc, monitor_values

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

    def law(self, x, q, tau_max, dt, sign=None):
        return [-v for v in super().law(x, q, tau_max, dt, sign)]


class _Symmetric(Fallback):
    """A fallback built to fail: its turn's matrix is symmetric, so the turn does work."""

    @staticmethod
    def turned(c, g, y):
        return [-c[0] * y[0] + g * y[1], -c[1] * y[1] + g * y[0]]


def _as(cls, fb):
    return cls(**{f.name: getattr(fb, f.name) for f in dataclasses.fields(Fallback)})


@pytest.mark.parametrize("fallback, why", [
    (_as(_Pushing, rigid_body_fallback(coupling=None)), "> 0 where"),
    (_as(_Pushing, rigid_body_fallback()), "is not alpha (-c o y + g S y)"),
    (_as(_Symmetric, rigid_body_fallback()), "2*alpha*g*x1*x2, which the turn g makes positive"),
    # the coupling's regressor is not the plant's: the in-flight estimate would be of another quantity
    (rigid_body_fallback(coupling=dataclasses.replace(RIGID_BODY_COUPLING, regressor=lambda x: x[0] * x[2])),
     "is not of the plant's coefficient"),
    # the storage without the inertia: the gyroscopic terms then do work
    (dataclasses.replace(rigid_body_fallback(), storage=lambda x, q: (x[0] ** 2 + x[1] ** 2 + x[2] ** 2) / 2),
     "is not the power of the inputs"),
    (dataclasses.replace(rigid_body_fallback(), outputs=lambda x, q: (x[0], -x[1])), "is not the power"),
])
def test_no_spin_up_fails_on_a_fallback_built_to_fail_it(small, fallback, why):
    bad = dataclasses.replace(small, fallback=fallback)
    c = no_spin_up_claim(bad)
    assert c.verdict == "fails" and c.kind == "exact" and why in c.evidence


@pytest.mark.parametrize("coupling", [None, RIGID_BODY_COUPLING])
def test_a_rate_gain_that_can_be_negative_leaves_no_spin_up_undecided(small, coupling):
    bad = dataclasses.replace(small, fallback=dataclasses.replace(
        rigid_body_fallback(coupling=coupling), inertia=lambda q: (q["j1"] - q["j2"], q["j2"])))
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


@pytest.mark.parametrize("kw, what", [(dict(ratio=0.0), "ratio"), (dict(ratio=1.5), "ratio"),
                                      (dict(excitation=-1.0), "excitation"), (dict(slow_fraction=math.inf), "slow"),
                                      (dict(turn_rate=0.0), "turn_rate")])
def test_a_coupling_with_unphysical_values_is_refused(kw, what):
    with pytest.raises(DesignError, match=what):
        dataclasses.replace(RIGID_BODY_COUPLING, **kw)


def test_a_slow_fraction_above_the_fraction_is_refused():
    with pytest.raises(DesignError, match="slow_fraction must be at most the fraction 0.1"):
        rigid_body_fallback(fraction=0.1, coupling=dataclasses.replace(RIGID_BODY_COUPLING, slow_fraction=0.2))


def test_the_turning_law_never_does_positive_work_in_floats(small):
    """The law in floats on random states, gains and signs: its power sum tau_i y_i is <= 0 and |tau_i| <= tau_max,
    at rest it is 0, and it turns: off the diagonal the turn is not 0."""
    fb, rng = small.fallback, np.random.default_rng(3)
    q = dict(zip(small.plant.param_names, small.plant.numeric_values))
    for _ in range(2000):
        x = rng.standard_normal(3) * 10.0 ** rng.uniform(-6, 1)
        tau = fb.law(list(x), q, 50.0, 0.2, float(rng.choice([-1.0, 0.0, 1.0])))
        assert tau[0] * x[0] + tau[1] * x[1] <= 0.0 and max(abs(t) for t in tau) <= 50.0
    assert fb.law([0.0, 0.0, 0.7], q, 50.0, 0.2) == [0.0, 0.0]
    c = fb.gains(q, 0.2, fb.share([0.01, 0.0, 1.0], q))
    assert abs(RIGID_BODY_COUPLING.turn([0.01, 0.0, 1.0], q, 1.0, c, 1.0)) > 0


def test_no_spin_up_needs_a_fallback(small):
    with pytest.raises(DesignError, match="needs a fallback"):
        dataclasses.replace(small, fallback=None, claims=("torque-bound", "no-spin-up"))
    assert "no-spin-up" not in dataclasses.replace(small, fallback=None, claims=None).claims


def _monitor(state, index, value):
    m = np.array(state["monitor"], float)
    m[index] = value
    return dict(state, monitor=m)


def _agreeing(design, state):
    """The state with a coupling estimate far on the model's side (these tests step from one x again and again, which
    the estimate would read as a body whose x3 does not move: rule 6)."""
    return _monitor(state, monitor_values(design).index("s_xy"), 1.0)


def test_a_late_plan_hands_over_sooner_while_it_raises_the_energy(small, warm):
    ref, p, state = warm
    fb, tr_cold = small.fallback, state["monitor"][2]
    elapsed = (fb.harm_deadline_ratio + 0.1) * tr_cold  # past the shorter deadline, within the longer one
    assert elapsed < fb.deadline_ratio * tr_cold - 5
    calm = _monitor(_monitor(_agreeing(small, state), 3, elapsed), 1, 1e9)  # E below its cold value: left alone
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
    q = dict(zip(small.plant.param_names, p[:3]))
    expect = fb.law(list(small.x0), q, T, dt)  # the estimate not yet excited: steered by the model's sign
    assert np.allclose(tau, expect, rtol=1e-12, atol=0)
    tau2, nxt2, info2 = ref.step(nxt, (0.0, 0.0, 0.3), p, small.sample)  # latched: no QP, the law at rest rates
    assert info2["fallback"] == 1 and info2["taken"] == 0 and np.all(tau2 == 0.0) and nxt2["fallback"] == 1


def test_a_body_that_contradicts_the_models_coupling_hands_over_once_the_estimate_is_excited(small, warm):
    ref, p, state = warm
    cp, names = small.fallback.coupling, monitor_values(small)
    xy, yy = names.index("s_xy"), names.index("s_yy")
    st = _monitor(_monitor(state, 0, 1e300), 1, 1e300)  # so that no other rule decides
    # the last x with x1 x2 of the other sign: this sample's mean regressor is 0, so the sums stay as set
    st = _monitor(_monitor(st, names.index("x_prev1"), -small.x0[0]), names.index("x_prev2"), small.x0[1])
    st = _monitor(st, names.index("x_prev3"), small.x0[2])
    theta = (p[0] - p[1]) / p[2]
    for sxy, syy, trip in ((-1.0 * cp.excitation, 2 * cp.excitation, 1),  # the other sign: handed over
                           (0.2 * theta * 2 * cp.excitation, 2 * cp.excitation, 1),  # a fifth of the model's
                           (0.3 * theta * 2 * cp.excitation, 2 * cp.excitation, 0),  # three tenths: left alone
                           (-1.0 * cp.excitation, 0.5 * cp.excitation, 0)):  # not yet excited: left alone
        _, nxt, info = ref.step(_monitor(_monitor(st, xy, sxy), yy, syy), small.x0, p, small.sample)
        assert info["fallback"] == trip, (sxy, syy)
        assert nxt["monitor"][xy] == sxy and nxt["monitor"][yy] == syy
    last = _monitor(_monitor(st, names.index("x_prev1"), 0.5), names.index("x_prev3"), 0.5)  # x_prev (0.5, .5, .5)
    _, nxt, _ = ref.step(last, (0.5, 0.5, 0.6), p, small.sample)
    phi = small.sample * (0.5 * 0.5 + 0.5 * 0.5) / 2
    assert nxt["monitor"][yy] == last["monitor"][yy] + phi * phi
    assert nxt["monitor"][xy] == last["monitor"][xy] + phi * (0.6 - 0.5)
    assert list(nxt["monitor"][names.index("x_prev1"):names.index("x_prev3") + 1]) == [0.5, 0.5, 0.6]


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


#: Bodies of the flight world's soak (seed 0's episodes 964 and 614, 472) and their starts: J12 near 0 and of the
#: other sign from the model's, then one of the model's sign whose start is nearly all x3.
_WRONG_SIGN = (((855.0303, 875.6891, 645.5224), (-0.089, 0.064, 0.385)),
               ((818.7851, 865.5264, 605.505), (-0.022, -0.256, -0.58)))
_X3_HEAVY = ((917.4148, 801.2173, 550.4297), (-0.031, -0.039, -1.392))


def _plain(small):
    return lower_nmpc(dataclasses.replace(small, fallback=dataclasses.replace(small.fallback, coupling=None)))


def _energy(run, body):
    return 0.5 * (run.x ** 2 @ np.asarray(body))


@pytest.mark.parametrize("body, x0", _WRONG_SIGN)
def test_on_a_body_with_j12_of_the_other_sign_the_estimate_hands_over_before_the_plan_spins_it_up(small, low, body,
                                                                                                   x0):
    """Plain damping and rules 1 to 5 hand over late and leave the body above its start energy; rule 6 hands over
    sooner, and the turning law leaves it below."""
    plain = closed_loop(_plain(small), x0, 60.0, true_params=np.asarray(body), noise=1e-3, seed=1)
    run = closed_loop(low, x0, 60.0, true_params=np.asarray(body), noise=1e-3, seed=1)
    e_plain, e = _energy(plain, body), _energy(run, body)
    assert e_plain[-1] > e_plain[0] and e[-1] < e[0]
    assert run.fallback.index(1) < plain.fallback.index(1)


def test_after_the_same_hand_over_the_turn_drains_x3_which_damping_alone_leaves(small, low):
    body, x0 = _X3_HEAVY
    plain = closed_loop(_plain(small), x0, 60.0, true_params=np.asarray(body), noise=1e-3, seed=1)
    run = closed_loop(low, x0, 60.0, true_params=np.asarray(body), noise=1e-3, seed=1)
    first = run.fallback.index(1)
    assert plain.fallback.index(1) == first  # the same rule at the same sample: only the law differs
    e_plain, e = _energy(plain, body), _energy(run, body)
    assert e[-1] < e[first] and e[-1] < 0.95 * e_plain[-1] and abs(run.x[-1, 2]) < abs(plain.x[-1, 2]) - 0.01
    # E' <= 0 is the law's at the measured state; held for the sample on the true body, and fed gyro noise, E may
    # rise by the hold's error: here by at most 2.2e-5 of itself a sample, on 2 of 273 samples
    rise = np.diff(e[first:]) / e[first:-1]
    assert rise.max() < 1e-4 and (rise > 0).sum() <= 5

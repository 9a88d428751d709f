"""nmpc-detumble-m4f's whitened QP (issue 19 section 1): cond(H) <= 1 + (rho + eps) / mu <= 1e4, by construction.

The plain QP (nmpc-detumble's, and the M4F's before, rho = 1e6, mu = 1e-4) has cond(H) near 1e8 along the
same run: the measurement tells the two apart.
"""

import dataclasses

import numpy as np
import pytest

from design.library import builtin
from design.nmpc import COND_MAX
from design.rti import lower_nmpc, qp_conditioning

WHITENED = ["nmpc-detumble-m4f"]


def _plain(d):
    old = {"rho": 1e6, "mu": 1e-4}
    gains = tuple(dataclasses.replace(g, default=old.get(g.name, g.default)) for g in d.gains)
    return dataclasses.replace(d, qp_form="plain", gains=gains)


@pytest.mark.parametrize("name", WHITENED)
def test_along_the_reference_run_the_hessian_keeps_its_bound(name):
    d = builtin(name)
    q = qp_conditioning(lower_nmpc(d))
    assert d.qp_form == "whitened" and q["qps"] > 150 and q["refused"] == 0
    assert q["cond_max"] <= q["bound"] <= COND_MAX
    assert q["cond_max"] > 0.99 * q["bound"]  # the bound is attained: rho's directions against mu's


@pytest.mark.parametrize("plain", [lambda: _plain(builtin("nmpc-detumble-m4f")), lambda: builtin("nmpc-detumble")],
                         ids=["m4f-plain", "nmpc-detumble"])
def test_the_plain_qp_is_ill_conditioned(plain):
    q = qp_conditioning(lower_nmpc(plain()))
    assert q["bound"] is None and q["cond_max"] > 1e7


@pytest.mark.parametrize("name", WHITENED)
def test_the_bound_holds_for_any_plan_and_state(name):
    """Random plans within their bounds and states up to 2 rad/s, rest included (where the end state's
    sensitivity loses rank and the metric's floor acts), at gains on and inside the rule's edge. A rollout
    that overflows gives QP data that are not finite, which the step refuses: those are not counted."""
    d = builtin(name)
    low = lower_nmpc(d)
    rng = np.random.default_rng(0)
    lay, names = d.layout, list(d.vector_names)
    checked = 0
    for rho, mu in ((1e3, 0.2), (9998.0, 1.0), (10.0, 5.0)):
        p = np.array(d.vector_defaults, float)
        p[names.index("rho")], p[names.index("mu")] = rho, mu
        bound = 1 + (rho + p[names.index("eps")]) / mu
        for k in range(20):
            w = np.concatenate([rng.uniform(-50, 50, lay.nu * lay.N), [rng.uniform(0, 40)]])
            x = np.zeros(3) if k == 0 else rng.uniform(-2, 2, 3)
            h = low.qp_data.call([w, x, p, d.sample])[0].full()
            if np.isfinite(h).all():
                assert np.linalg.cond(h) <= bound * (1 + 1e-9), (rho, mu, k)
                checked += 1
    assert checked >= 30

"""Controller states that really integrate in float: 10^7 noisy samples, float build against double build."""

import pytest

from design.library import builtin
from harness.drift import drift

pytestmark = pytest.mark.c


def test_float_estimates_follow_the_double_build_over_ten_million_steps():
    """sigma = 1e-3 rad/s, one noise sequence for both builds. Without the compensated commit the float
    build's J23_hat ends 3.2% of the largest change away (it stops moving once its increments fall below
    half an ulp); with it, about 1e-7 %."""
    r = drift(builtin("paper-adaptive"), steps=10_000_000, sigma=1e-3, seed=2017)
    assert r.largest_change > 0.1
    assert r.worst <= 0.01, (r.double, r.float)
    assert r.worst <= 1e-5  # far inside the bound: the commit loses nothing float can hold


@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("name", ["paper-known", "paper-adaptive"])
def test_the_increment_is_the_steps_own_arithmetic(name, method):
    """xi + delta is CasADi's xi_next bit for bit, and tau is the step's tau: the double build commits
    exactly what the step computed."""
    import numpy as np

    from codegen.increment import step_increment
    from codegen.lowering import lower

    low = lower(builtin(name), method)
    inc = step_increment(low)
    rng = np.random.default_rng(9)
    p0 = np.array(low.design.vector_defaults)
    for _ in range(300):
        x = rng.normal(size=3) * 10.0 ** rng.uniform(-3, 2, 3)
        xi = rng.normal(size=low.nxi) * 10.0 ** rng.uniform(-3, 2, low.nxi)
        p, dt = p0 * 10.0 ** rng.uniform(-0.5, 0.5, p0.size), 10.0 ** rng.uniform(-4, -1)
        tau, xi_next = low.step(x, xi, p, dt)
        tau2, delta = inc(x, xi, p, dt)
        assert np.array_equal(xi + delta.full().ravel(), xi_next.full().ravel())
        assert np.array_equal(tau.full(), tau2.full())

"""An estimator's float build over a long noisy run against its double build (issue 18 §2): the short version of
`rbsteer bench`'s 1e7-step row (measured there: ekf-rigid-body's worst estimate 0.37% of the double build's)."""

import numpy as np
import pytest

from design.library import builtin
from harness.estimator_drift import BOUND, estimator_drift


@pytest.mark.c
def test_the_float_estimates_follow_the_double_build():
    """200,000 gyro samples on a body 5% off the nominal one: both builds' estimates near the truth, the float one
    within 1% of the double one, both covariances symmetric positive definite, every step OK."""
    r = estimator_drift(builtin("ekf-rigid-body"), steps=200_000)
    assert r.holds and r.worst <= BOUND
    assert r.worst > 0  # float is not double
    assert np.max(np.abs(r.double - np.array(r.truth)) / np.abs(r.truth)) < 0.05  # and they estimate the body
    assert r.codes == {"double": 0, "float": 0}


def test_the_drift_check_fails_where_it_should():
    """A float estimate 2% off, or a covariance that is not positive definite, fails the check."""
    names, truth = ("a", "b"), (1.0, 2.0)
    ok = dict(design="x", steps=1, sigma=1e-3, names=names, truth=truth, double=np.array([1.0, 2.0]),
              float=np.array([1.0, 2.0]), covariance={"double": np.eye(2), "float": np.eye(2)},
              codes={"double": 0, "float": 0})
    from harness.estimator_drift import EstimatorDrift

    assert EstimatorDrift(**ok).holds
    assert not EstimatorDrift(**dict(ok, float=np.array([1.02, 2.0]))).holds
    assert not EstimatorDrift(**dict(ok, covariance={"double": np.eye(2), "float": np.diag([1.0, -1e-9])})).holds
    assert not EstimatorDrift(**dict(ok, covariance={"double": np.eye(2),
                                                     "float": np.array([[1.0, 0.1], [0.0, 1.0]])})).holds
    assert not EstimatorDrift(**dict(ok, codes={"double": 0, "float": 1})).holds


@pytest.mark.c
def test_bench_prints_the_drift_row(capsys):
    import json

    from rbsteer.cli import main

    args = ["bench", "--design", "ekf-rigid-body", "--calls", "200", "--runs", "1", "--no-callgrind", "--latency-runs",
            "0", "--campaign-runs", "0", "--fuzz-seconds", "0", "--flight-runs", "0", "--drift-steps", "20000"]
    assert main([*args, "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["estimator"]["drift"]["ekf-rigid-body"]
    assert row["steps"] == 20000 and row["holds"] and row["positive_definite"] == {"double": True, "float": True}
    assert main([*args[:-1], "0"]) == 0
    assert "drift is skipped (--drift-steps 0)" in capsys.readouterr().out

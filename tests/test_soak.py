"""The soak benchmark builds and runs both adaptive designs' C (a smoke run, not the soak itself)."""

from pathlib import Path

import pytest

from harness.soak import DESIGNS, build, run

pytestmark = pytest.mark.c

ROOT = Path(__file__).resolve().parents[1]


def test_soak_runs_both_designs_and_the_robust_estimates_stay_small(tmp_path):
    final = {}
    for name in DESIGNS:
        rows = run(build(name, ROOT / "generated_c", tmp_path), steps=20_000, dt=1e-3, noise=1e-2, reports=4)
        assert len(rows) == 4 and all(r[-1] == 0 for r in rows)  # no refused step
        final[name] = rows[-1][-4:-1]
    # paper's J23_hat near 0.69 after 20 s from 0; the leak keeps the robust one well inside [-1, 1]
    assert abs(final["paper-adaptive-robust"][0]) < abs(final["paper-adaptive"][0])

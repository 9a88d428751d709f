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


def test_the_nmpc_soak_without_the_monitor_spins_bodies_up_and_with_it_none():
    """Issue 22 §3: the same 24 episodes of the flight world (seeded), the C step with its monitor and without."""
    from design.library import builtin
    from harness.nmpc_soak import soak_nmpc

    d = builtin("nmpc-detumble-m4f")
    with_monitor = soak_nmpc(d, episodes=24, seconds=60.0, seed=5)
    without = soak_nmpc(d, episodes=24, seconds=60.0, seed=5, monitor=False)
    assert without.spun_up >= 1 and without.worst_ratio > 2  # a body left faster than it started
    assert with_monitor.spun_up == 0 and with_monitor.worst_ratio < 1
    assert with_monitor.handed >= 1 and with_monitor.times["fallback"][0] > 0
    for r in (with_monitor, without):
        assert r.non_ok == 0 and r.non_finite == 0 and r.episodes == 24 and len(r.e0) == 24


def test_the_nmpc_soak_refuses_a_design_without_a_fallback():
    import dataclasses

    from design.errors import RbsteerError
    from design.library import builtin
    from harness.nmpc_soak import soak_nmpc

    d = dataclasses.replace(builtin("nmpc-detumble-m4f"), fallback=None, claims=None)
    with pytest.raises(RbsteerError, match="no fallback"):
        soak_nmpc(d, episodes=1, seconds=1.0)

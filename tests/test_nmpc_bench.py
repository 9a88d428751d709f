"""`rbsteer bench`'s NMPC section (rbsteer.nmpc_bench), short: each figure stays with its design and its row
when the parts no clock measures run side by side."""

import numpy as np
import pytest

from design.library import builtin
from rbsteer.nmpc_bench import format_nmpc, nmpc_bench

pytestmark = pytest.mark.c


def test_the_section_keeps_each_figure_with_its_design(monkeypatch):
    """Without the image on QEMU (tests/test_target.py runs it), which would add 15 s."""
    import harness.target

    monkeypatch.setattr(harness.target, "missing_tools", lambda: ["qemu-system-arm"])
    d = builtin("nmpc-detumble-m4f")
    rep = nmpc_bench([d], runs=1, soak_episodes=3, replay_starts=1, solver_starts=1, projection_runs=2)
    (entry,) = rep["designs"]
    assert entry["design"] == d.name and entry["ratio"] is not None and entry["step_median_ms"] > 0
    assert "m4f_image" not in entry
    assert [e["design"] for e in rep["bound"]["designs"]] == [d.name]
    (replay,) = rep["qp_replay"]
    assert replay["design"] == d.name and replay["starts"] == 1
    assert "skipped" in replay or (replay["report"] == "" and replay["returncode"] == 0 and replay["differ"] == 0)
    assert [(r["design"], r["monitor"], r["episodes"]) for r in rep["soak"]] == [(d.name, True, 3),
                                                                                 (d.name, False, 3)]
    assert rep["soak"][0]["handed_over"] is not None and rep["soak"][1]["handed_over"] is None
    (solvers,) = rep["qp_solvers"]
    assert solvers["design"] == d.name and solvers["starts"] == 1 and "qrqp" in solvers["solvers"]
    text = format_nmpc(rep)
    assert f"soak {d.name}: 3 episodes" in text and f"soak {d.name} without its monitor: 3 episodes" in text
    assert f"  QP solvers, {d.name}: " in text and "    daqp: solved" in text
    (pr,) = rep["projections"]
    assert pr["design"] == d.name and pr["runs"] == 2
    assert f"  the QP solver over the flight world, {d.name}: 2 closed" in text
    (fq,) = rep["float_qp"]
    assert fq["design"] == d.name and f"  QP in float, {d.name}: " in text


def test_a_soak_program_built_beforehand_runs_the_same_episodes(tmp_path):
    from harness.nmpc_soak import build_soak, soak_nmpc

    d = builtin("nmpc-detumble-m4f")
    exe = build_soak(d, tmp_path / "without", monitor=False)
    given = soak_nmpc(d, episodes=4, monitor=False, exe=exe)
    built_here = soak_nmpc(d, episodes=4, monitor=False)
    assert np.array_equal(given.e_end, built_here.e_end) and given.handed == built_here.handed == 0

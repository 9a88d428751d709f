"""The campaign rows of `rbsteer bench` (a smoke run on a tiny count: figures printed, none asserted)."""

from __future__ import annotations

import json

import pytest

from rbsteer.cli import main

pytestmark = pytest.mark.c

FAST_STEP = ["--calls", "1000", "--runs", "1", "--no-callgrind", "--latency-runs", "0", "--fuzz-seconds", "0",
             "--flight-runs", "0"]


def test_bench_prints_the_campaign_rows_side_by_side(capsys):
    assert main(["bench", "--design", "smooth-steering", *FAST_STEP, "--campaign-runs", "2",
                 "--campaign-repeats", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["campaign"]
    assert [(r["design"], r["world"]) for r in rows] == [("smooth-steering", "ideal"), ("smooth-steering", "issue")]
    for r in rows:
        assert r["c_runs_per_s"] > 0 and r["casadi_runs_per_s"] > 0 and r["dask_runs_per_s"] > 0
        assert len(r["c_runs"]) == len(r["dask_runs"]) == 1 and r["dask_workers"] >= 1
        assert r["dask_overhead"] < 1


def test_the_campaign_table_has_every_column():
    from rbsteer.campaign_bench import CampaignBenchRow, format_rows

    row = CampaignBenchRow("paper-adaptive", "issue", 200, 260.0, [260.0], 20.0, [20.0], 480.0, [480.0], 2, 0.02)
    text = format_rows([row, CampaignBenchRow("smooth-steering", "ideal", 200, 200.0, [200.0], 20.0, [20.0], 380.0,
                                              [380.0], 2, 0.03)])
    assert "paper-adaptive    issue      260.0      20.0     13.0x     480.0     240.0      2.0%   met" in text
    assert "missed by 20%" in text and "LocalCluster of 2 workers" in text

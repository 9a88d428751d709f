"""`rbsteer bench`: each kind's benchmark section, the toolchain's cold latency and the campaign throughput."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["run"]


def run(design=(), json=False, calls=1_000_000, runs=5, no_callgrind=False, latency_runs=3, campaign_runs=200,
        campaign_repeats=3, soak_episodes=1000, fuzz_seconds=5, load_timeout=None, on_stuck=None, emit=say) -> Report:
    import json as _json
    import tempfile
    from pathlib import Path

    from harness.bench import as_json, format_report, latency
    from rbsteer import campaign_bench, kinds

    designs = load(design, load_timeout, on_stuck)
    groups: dict = {}  # each kind's part -> its designs, in the order given
    for d in designs:
        groups.setdefault(kinds.part(d), []).append(d)
    sections = [(part.bench_key, *part.bench(ds, {"calls": calls, "runs": runs, "callgrind": not no_callgrind,
                                                    "soak_episodes": soak_episodes}))
                for part, ds in groups.items()]
    lat = None
    if latency_runs:
        with tempfile.TemporaryDirectory() as tmp:
            lat = latency(latency_runs, Path(tmp))
    camp = []
    if campaign_runs:
        names = [n for n in design if n in campaign_bench.DESIGNS] if design else campaign_bench.DESIGNS
        if names:
            camp = campaign_bench.bench_campaigns(names, campaign_runs, campaign_repeats)
    from harness.fuzz import bench_section

    fuzz = bench_section(designs, fuzz_seconds)
    if json:
        values = {p.bench_key: p.bench_empty for p in kinds.RUNS.parts()}  # every kind's key, run or not
        values.update({key: value for key, value, _ in sections})
        emit(_json.dumps({**values, "latency": as_json([], lat)["latency"],
                          "campaign": campaign_bench.as_json(camp), "fuzz": fuzz.json}, indent=2))
    else:
        parts = [text for _, _, text in sections if text]
        parts += [format_report([], lat) if lat else "", campaign_bench.format_rows(camp), fuzz.text]
        emit("\n\n".join(t for t in parts if t))
    return Report(0, {"sections": sections, "latency": lat, "campaign": camp, "fuzz": fuzz.json})

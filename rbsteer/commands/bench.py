"""`rbsteer bench`: each kind's section, the toolchain's latency (cold and cached), the campaign throughput and
the flight world against issue 18's targets."""

from __future__ import annotations

from . import Report, load, say

__all__ = ["QUICK", "run"]

#: --quick: every section's figures from fewer, shorter runs (it caps these options)
QUICK = {"calls": 20_000, "runs": 1, "latency_runs": 1, "campaign_runs": 40, "campaign_repeats": 1,
         "soak_episodes": 50, "fuzz_seconds": 2, "flight_runs": 20, "flight_references": 4, "drift_steps": 100_000}


def run(design=(), json=False, calls=1_000_000, runs=5, no_callgrind=False, latency_runs=3, campaign_runs=200,
        campaign_repeats=3, soak_episodes=1000, fuzz_seconds=5, flight_runs=1000, flight_references=100,
        drift_steps=10_000_000, quick=False, load_timeout=None, on_stuck=None, emit=say) -> Report:
    import json as _json
    import tempfile
    from pathlib import Path

    from harness.bench import LATENCY, as_json, format_report, latency
    from rbsteer import campaign_bench, flight_bench, kinds, progress

    if quick:
        (calls, runs, latency_runs, campaign_runs, campaign_repeats, soak_episodes, fuzz_seconds, flight_runs,
         flight_references, drift_steps) = (min(v, QUICK[k]) for k, v in (
            ("calls", calls), ("runs", runs), ("latency_runs", latency_runs), ("campaign_runs", campaign_runs),
            ("campaign_repeats", campaign_repeats), ("soak_episodes", soak_episodes), ("fuzz_seconds", fuzz_seconds),
            ("flight_runs", flight_runs), ("flight_references", flight_references), ("drift_steps", drift_steps)))
    designs = load(design, load_timeout, on_stuck)
    from codegen.generate import decide_in_parallel

    decide_in_parallel(designs)  # every section generates C: its headers' verdicts, decided once, on every core
    groups: dict = {}  # each kind's part -> its designs, in the order given
    for d in designs:
        groups.setdefault(kinds.part(d), []).append(d)
    names = [n for n in design if n in campaign_bench.DESIGNS] if design else campaign_bench.DESIGNS
    names = names if campaign_runs else []
    flying = ([n for n in flight_bench.DESIGNS if n.removesuffix(flight_bench.FLOAT) in design] if design
              else list(flight_bench.DESIGNS))  # a composition's float row with it
    flying = flying if flight_runs else []
    total = (2 * len(designs) + latency_runs * sum(w for _, _, w in LATENCY.values())
             + len(names) * 2 * campaign_repeats + len(flying))
    with progress.steps(total, "bench --quick" if quick else "bench"):
        sections = []
        for part, ds in groups.items():
            progress.step(f"{part.bench_key} ({len(ds)} design{'s' if len(ds) > 1 else ''})", weight=2 * len(ds))
            sections.append((part.bench_key, *part.bench(ds, {"calls": calls, "runs": runs, "quick": quick,
                                                              "callgrind": not no_callgrind,
                                                              "soak_episodes": soak_episodes,
                                                              "drift_steps": drift_steps})))
        lat = None
        if latency_runs:
            with tempfile.TemporaryDirectory() as tmp:
                lat = latency(latency_runs, Path(tmp), on_step=progress.step)
        camp = campaign_bench.bench_campaigns(names, campaign_runs, campaign_repeats) if names else []
        from harness.fuzz import bench_section

        fuzz = bench_section(designs, fuzz_seconds)
        flight = flight_bench.flight_bench(flight_runs, flight_references, flying) if flying else []
    if json:
        values = {p.bench_key: p.bench_empty for p in kinds.RUNS.parts()}  # every kind's key, run or not
        values.update({key: value for key, value, _ in sections})
        emit(_json.dumps({"quick": quick, **values, "latency": as_json([], lat)["latency"],
                          "campaign": campaign_bench.as_json(camp), "fuzz": fuzz.json,
                          "flight": flight_bench.as_json(flight)}, indent=2))
    else:
        parts = [f"quick bench (--quick: {', '.join(f'{k} {v}' for k, v in QUICK.items())}): "
                 "fewer and shorter runs, noisier figures"] if quick else []
        parts += [text for _, _, text in sections if text]
        parts += [format_report([], lat) if lat else "", campaign_bench.format_rows(camp), fuzz.text,
                  flight_bench.format_flight(flight) if flight else ""]
        emit("\n\n".join(t for t in parts if t))
    return Report(0, {"sections": sections, "latency": lat, "campaign": camp, "fuzz": fuzz.json, "flight": flight,
                      "quick": quick})

"""The C harness: every built-in design in double and float, under sanitizers, and proof it can fail."""

import json
import subprocess
from pathlib import Path

import pytest

from codegen.api import CODE
from codegen.lowering import lower
from design.errors import RbsteerError
from design.library import ALL, BUILTIN, COMPOSITIONS, builtin
from harness.build import HarnessBuildError, find_compiler
from harness.run import run_harness
from harness.vectors import N_RANDOM, build_vectors
from rbsteer.cli import main

pytestmark = pytest.mark.c
RATE_DAMPER = str(Path(__file__).parent / "designs" / "rate_damper.py")
TANH_SAT = str(Path(__file__).parent / "designs" / "tanh_sat_damper.py")  # docs/designs.md's example


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("name", list(BUILTIN))
def test_builtin_design_passes_both_modes(name, real):
    res = run_harness(builtin(name), real)
    assert res.ok, "\n".join(m.output for m in res.modes)
    vec, loop, api = res.modes
    assert vec.passed >= 3 * N_RANDOM and vec.failed == 0
    assert loop.passed == 20000 // 100 + 1 and loop.failed == 0
    assert api.passed > 0
    for mode in res.modes:  # the closing line is the harness's own count, and it failed nothing
        assert mode.output.splitlines()[-1] == f"{mode.passed} passed, 0 failed"


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("name", list(BUILTIN))
def test_sanitizers_report_nothing(name, real):
    res = run_harness(builtin(name), real, sanitize=True, n_random=200, steps=2000)
    assert res.ok, "\n".join(m.output for m in res.modes)
    assert not any("runtime error" in m.output or "Sanitizer" in m.output for m in res.modes)


def test_double_build_is_bit_identical_to_casadi():
    res = run_harness(builtin("paper-adaptive"), "double", n_random=200, steps=2000)
    vec, loop, _ = res.modes
    assert vec.output.count("worst 0 ulp") == 5
    assert "worst relative error 0 " in loop.output


def test_vectors_exercise_every_error_code():
    for name in BUILTIN:
        for real in ("double", "float"):
            recs = build_vectors(lower(builtin(name)), real, n_random=5)
            codes = {r.rc for r in recs}
            want = ["OK", "ERR_X", "ERR_DT", "ERR_PARAM", "ERR_RESULT"] + (["ERR_STATE"] if BUILTIN[name]().xi_names
                                                                          else [])  # no state, no bad state
            assert {CODE[k] for k in want} <= codes, (name, real)
            assert any(r.rc == CODE["ERR_RESULT"] and r.note == "overflow" for r in recs), (name, real)


def _exe_and_files(tmp_path, name="paper-known"):
    res = run_harness(builtin(name), "double", work=tmp_path, n_random=50, steps=1000)
    assert res.ok
    return tmp_path / "obj-double" / "harness", tmp_path / "vectors-double.txt", tmp_path / "closed-loop-double.txt"


def _corrupt_line(path: Path, kind: str, edit):
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):
        if line.startswith(kind + " 0 "):
            lines[i] = edit(line)
            break
    path.write_text("\n".join(lines) + "\n")


def test_harness_fails_on_an_output_off_by_a_few_ulp(tmp_path):
    exe, vec, _ = _exe_and_files(tmp_path)

    def nudge(line):
        tokens = line.split()
        n_in = int(tokens[2])
        pos = 3 + n_in + 1  # first expected output
        tokens[pos] = repr(float(tokens[pos]) * (1 + 1e-14) + 1e-300)
        return " ".join(tokens)

    _corrupt_line(vec, "S", nudge)
    run = subprocess.run([str(exe), "vectors", str(vec)], capture_output=True, text=True, check=False)
    assert run.returncode == 1
    assert "outputs outside tolerance" in run.stderr and run.stdout.rstrip().endswith("1 failed")


def test_harness_fails_on_a_wrong_return_code(tmp_path):
    exe, vec, _ = _exe_and_files(tmp_path)
    _corrupt_line(vec, "C", lambda line: line.replace("C 0 ", f"C {CODE['ERR_X']} ", 1))
    run = subprocess.run([str(exe), "vectors", str(vec)], capture_output=True, text=True, check=False)
    assert run.returncode == 1 and "return code 0, expected 2" in run.stderr


def test_closed_loop_mode_fails_on_a_drifted_sample(tmp_path):
    exe, _, loop = _exe_and_files(tmp_path)
    lines = loop.read_text().splitlines()
    tokens = lines[-1].split()
    tokens[3] = repr(float(tokens[3]) + 1e-7)  # x3 at the last sample
    lines[-1] = " ".join(tokens)
    loop.write_text("\n".join(lines) + "\n")
    run = subprocess.run([str(exe), "closed-loop", str(loop)], capture_output=True, text=True, check=False)
    assert run.returncode == 1 and run.stdout.rstrip().endswith("1 failed")


def test_euler_method(tmp_path):
    res = run_harness(builtin("paper-adaptive"), "double", method="euler", n_random=100, steps=2000)
    assert res.ok


def test_user_design_file_through_generate_and_harness(tmp_path, capsys):
    assert main(["generate", "--design", RATE_DAMPER, "--out", str(tmp_path)]) == 0
    assert (tmp_path / "rbs_rate_damper.h").is_file()
    assert main(["harness", "--design", RATE_DAMPER, "--real", "double", "--real", "float"]) == 0
    out = capsys.readouterr().out
    assert "== rate-damper (double) ==" in out and "== rate-damper (float) ==" in out


def test_law_with_design_functions_through_harness(capsys):
    assert main(["harness", "--design", TANH_SAT, "--real", "double", "--real", "float"]) == 0
    out = capsys.readouterr().out
    assert "== tanh-sat-damper (double) ==" in out and "== tanh-sat-damper (float) ==" in out


def test_missing_compiler_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(HarnessBuildError, match="no C compiler found"):
        find_compiler()
    assert main(["harness", "--design", "smooth-steering"]) == 2
    assert "no C compiler found" in capsys.readouterr().err


def test_build_is_the_main_job(tmp_path, capsys, with_builtin_verdicts):
    assert main(["build", "--out", str(tmp_path / "gen")]) == 0
    out = capsys.readouterr().out
    assert f"requirements held {len(ALL)}/{len(ALL)}" in out and "result:   ok" in out
    assert "paper claims found false (7): eq1-g2, bracket-g5, setpoint-wlog" in out
    assert out.count("harness:  ") == len(ALL)
    # the compile stage counts the libraries where the Makefile writes them (it once said 0): the double
    # build of every design and the glue of every composition; its scratch folder removed
    assert f"gen/Makefile: {len(ALL) + len(COMPOSITIONS)} static libraries, 0 warnings" in out, out
    assert not (tmp_path / "gen" / "build").exists()


@pytest.mark.parametrize("method", ["rk4", "euler"])
@pytest.mark.parametrize("name", list(BUILTIN))
def test_hand_written_reference_and_sympy_agree_with_the_generated_c(tmp_path, name, method):
    from harness.bench import IMPLS, bench_design

    res = bench_design(builtin(name), method, tmp_path, calls=2000, runs=1, callgrind=False)
    assert res.check.startswith("check against (b): (a) worst 0,")  # bench raises if any disagrees
    # row (d) is absent, and says why, for a design harness/reference.c has no hand-written law for
    assert [r.impl for r in res.rows] == [i for i in IMPLS if i not in res.absent]
    assert all(r.ns_median > 0 and (r.text_bytes is None or r.text_bytes > 0) for r in res.rows)
    assert res.graph_ops > 0


def test_bench_command_prints_every_row(capsys):
    assert main(["bench", "--design", "smooth-steering", "--calls", "1000", "--runs", "1",
                 "--latency-runs", "0", "--campaign-runs", "0", "--fuzz-seconds", "0", "--flight-runs", "0"]) == 0
    out = capsys.readouterr().out
    for method in ("rk4", "euler"):
        assert f"smooth-steering, {method}: CasADi graph" in out
    for impl in ("(a) generated API step", "(b) raw CasADi call", "(c) SymPy codegen + CSE",
                 "(d) hand-written reference"):
        assert out.count(impl) == 2
    assert out.count("targets:") == 2


def test_bench_quick_is_marked_in_the_text_and_the_json(capsys):
    args = ["bench", "--quick", "--design", "smooth-steering", "--calls", "500", "--no-callgrind", "--latency-runs",
            "0", "--campaign-runs", "0", "--flight-runs", "0", "--fuzz-seconds", "0", "--drift-steps", "0"]
    assert main(args) == 0
    assert capsys.readouterr().out.startswith("quick bench (--quick: calls 20000, runs 1,")
    assert main([*args, "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    assert values["quick"] is True and {r["design"] for r in values["results"]} == {"smooth-steering"}


def test_latency_rows_time_verify_and_build_cold_and_cached_side_by_side(tmp_path, monkeypatch):
    from harness import bench

    caches = []

    def fake_run(args, env, **kw):
        caches.append((args[3], env["RBSTEER_CACHE_DIR"], "RBSTEER_CACHE" in env))
        return subprocess.CompletedProcess(args, 0, "", "")

    monkeypatch.setattr(bench.subprocess, "run", fake_run)
    lat = bench.latency(2, tmp_path)
    assert list(lat) == list(bench.LATENCY) and all(len(runs) == 2 for _, runs in lat.values())
    first = dict(zip(bench.LATENCY, caches[:len(bench.LATENCY)]))
    assert first["verify cached"][1] == first["verify cold"][1] != first["build cold"][1] == first["build cached"][1]
    cold = sum(1 for _, again, _ in bench.LATENCY.values() if not again)  # each starts on a fresh cache
    assert cold >= 4 and len({c for _, c, _ in caches}) == 2 * cold and not any(off for _, _, off in caches)
    text = bench.format_report([], lat)
    assert "rbsteer verify cold" in text and "rbsteer build cached" in text and "target 4 s: met" in text


def test_the_host_harness_runs_designs_on_every_core_and_reports_in_order(monkeypatch):
    """Two designs on two workers: printed in the order named; the second's error raised after the first's output,
    as a run one by one raises it."""
    from harness import kinds
    from harness.run import HarnessResult, ModeResult
    from rbsteer.commands import harness as harness_command

    def run(d, real, method, sanitize):
        if d.name == "adaptive-steering":
            raise RbsteerError("adaptive-steering: no compiler today")
        return HarnessResult(d.name, real, [ModeResult("vectors", 3, 0, f"{d.name} vectors 3 passed", 0)])

    monkeypatch.setattr(kinds, "run", run)
    monkeypatch.setenv("RBSTEER_JOBS", "2")
    lines = []
    ok = harness_command._on_host([(builtin("smooth-steering"), "double"), (builtin("paper-known"), "double")],
                                  "rk4", False, lines.append)
    assert ok.code == 0 and lines == ["== smooth-steering (double) ==", "smooth-steering vectors 3 passed",
                                      "== paper-known (double) ==", "paper-known vectors 3 passed"]
    lines.clear()
    with pytest.raises(RbsteerError, match="no compiler today"):
        harness_command._on_host([(builtin("smooth-steering"), "double"), (builtin("adaptive-steering"), "double")],
                                 "rk4", False, lines.append)
    assert lines == ["== smooth-steering (double) ==", "smooth-steering vectors 3 passed"]


# -- the harness programs' objects, kept by what they are compiled from ------------------------------------------


def _program(folder, body="return 0;"):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "k.h").write_text("#define K 3\n")
    (folder / "main.c").write_text(f'#include "k.h"\nint main(void) {{ {body} }}\n')
    return folder / "main.c"


def test_an_object_is_kept_by_content_reused_from_another_folder_and_rebuilt_when_its_c_changes(tmp_path, monkeypatch):
    import harness.build

    objects = tmp_path / "objects"
    monkeypatch.setattr(harness.build, "objects_folder", lambda: objects)
    cc = find_compiler()
    common = ["-std=c99", "-O1", f"-I{tmp_path / 'a'}"]
    first = harness.build.link_program(cc, common, [(_program(tmp_path / "a"), [])], tmp_path / "a" / "p")
    assert subprocess.run([str(first)], check=False).returncode == 0
    (kept,) = objects.glob("main-*.o")
    stamp = kept.stat().st_mtime_ns
    common_b = ["-std=c99", "-O1", f"-I{tmp_path / 'b'}"]
    harness.build.link_program(cc, common_b, [(_program(tmp_path / "b"), [])], tmp_path / "b" / "p")
    assert list(objects.glob("main-*.o")) == [kept] and kept.stat().st_mtime_ns == stamp  # reused, not rebuilt
    assert str(tmp_path).encode() not in kept.read_bytes()  # no folder of the build in it
    (tmp_path / "b" / "k.h").write_text("#define K 4\n")  # a header it includes changed: compiled again
    harness.build.link_program(cc, common_b, [(tmp_path / "b" / "main.c", [])], tmp_path / "b" / "p")
    changed = _program(tmp_path / "c", "return K - 3;")  # the source changed: compiled again
    exe = harness.build.link_program(cc, ["-std=c99", "-O1", f"-I{tmp_path / 'c'}"], [(changed, [])],
                                     tmp_path / "c" / "p")
    assert len(list(objects.glob("main-*.o"))) == 3 and subprocess.run([str(exe)], check=False).returncode == 0


def test_a_damaged_kept_object_is_compiled_again_not_trusted(tmp_path, monkeypatch):
    import harness.build

    objects = tmp_path / "objects"
    monkeypatch.setattr(harness.build, "objects_folder", lambda: objects)
    cc, common = find_compiler(), ["-std=c99", f"-I{tmp_path / 'a'}"]
    harness.build.link_program(cc, common, [(_program(tmp_path / "a"), [])], tmp_path / "a" / "p")
    (kept,) = objects.glob("main-*.o")
    kept.write_bytes(b"not an object")
    exe = harness.build.link_program(cc, common, [(tmp_path / "a" / "main.c", [])], tmp_path / "a" / "q")
    assert subprocess.run([str(exe)], check=False).returncode == 0 and kept.read_bytes() != b"not an object"


def test_objects_are_kept_in_the_cache_folder_unless_the_cache_is_off_or_the_build_wants_debug_information(
        tmp_path, monkeypatch, _shared_objects):
    import harness.build

    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("RBSTEER_CACHE", "on")
    assert _shared_objects() == tmp_path / "cache" / "objects"
    monkeypatch.setenv("RBSTEER_CACHE", "off")
    assert _shared_objects() is None
    monkeypatch.setattr(harness.build, "objects_folder", _shared_objects)
    cc = find_compiler()
    harness.build.link_program(cc, ["-std=c99", f"-I{tmp_path / 'a'}"], [(_program(tmp_path / "a"), [])],
                               tmp_path / "a" / "p")
    assert (tmp_path / "a" / "main.o").is_file() and not (tmp_path / "cache").exists()  # beside the program
    monkeypatch.setenv("RBSTEER_CACHE", "on")
    harness.build.link_program(cc, ["-std=c99", "-g", f"-I{tmp_path / 'b'}"], [(_program(tmp_path / "b"), [])],
                               tmp_path / "b" / "p")
    assert (tmp_path / "b" / "main.o").is_file() and not (tmp_path / "cache" / "objects").exists()

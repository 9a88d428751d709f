"""The fuzz targets (harness/fuzz_*.c): a short run of each built-in's, and the oracle against C APIs built to
break the contract (the shared contract template corrupted, as in tests/test_harness_catches.py)."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from test_harness_catches import ENTRY_ERROR, _with_template  # the same corruption of the templates

import harness.fuzz
from design.library import ALL, builtin
from harness.fuzz import fuzz_design, fuzz_refusal
from harness.kinds import fuzz_target, refusal
from rbsteer.cli import main

WHY = fuzz_refusal()
needs_libfuzzer = pytest.mark.skipif(WHY is not None, reason=WHY or "")
pytestmark = [pytest.mark.c]

#: Inputs of a short run: a closed-form law's step takes microseconds, an NMPC's cold one about 0.1 s.
SHORT = {"closed-form": {"runs": 20_000}, "nmpc": {"seconds": 3}}


def _short(name):
    return SHORT["nmpc" if fuzz_target(builtin(name)).program == "fuzz_nmpc.c" else "closed-form"]


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """One work folder for the module, each run from an empty corpus (`_fresh`). Its objects/ is one folder
    for every test process (pytest-xdist's workers) of the run: an object is built once, by the first that
    needs it, the others waiting on its lock (an NMPC's CasADi file takes half a minute or more under the
    sanitizers)."""
    import os

    base = tmp_path_factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "fuzz-objects"
    shared.mkdir(exist_ok=True)
    work = tmp_path_factory.mktemp("fuzz")
    (work / "objects").symlink_to(shared, target_is_directory=True)
    return work


def _fresh(work, name):
    shutil.rmtree(work / f"{name}-double", ignore_errors=True)
    return work


#: Every built-in but nmpc-detumble and nmpc-reorient, whose C is nmpc-detumble-m4f's at N = 20 (the same
#: target and contract, on three states or six; each a CasADi file of 275 KB or more that takes 90 s to build
#: under the sanitizers); `rbsteer fuzz` runs them.
SHORT_RUN = [n for n in ALL if n not in ("nmpc-detumble", "nmpc-reorient") and refusal(builtin(n), fuzz=True) is None]


@needs_libfuzzer
@pytest.mark.parametrize("name", SHORT_RUN)
def test_a_short_run_of_every_builtins_target_finds_no_violation(work, name):
    res = fuzz_design(builtin(name), _fresh(work, name), **_short(name))
    assert res.executions > 0, res.output[-2000:]
    assert res.ok, f"{res.violation}\nreproducer: {res.reproducer}\n{res.output[-3000:]}"
    assert res.corpus > 0 and res.reproducer is None


@needs_libfuzzer
def test_a_float_build_runs_too(work):
    res = fuzz_design(builtin("paper-adaptive"), work, "float", runs=20_000)
    assert res.executions > 0 and res.ok, res.violation


def test_a_precision_a_named_design_refuses_is_one_line(capsys):
    if WHY:
        pytest.skip(WHY)
    assert main(["fuzz", "--design", "nmpc-detumble", "--real", "float", "--seconds", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nmpc-detumble" in err and "double" in err


def _caught(work, name, runs=200_000, timeout=harness.fuzz.TIMEOUT):
    """The run of ``name``'s target built from the templates as corrupted now: it must find a violation."""
    res = fuzz_design(builtin(name), _fresh(work, name), runs=runs, seconds=60, timeout=timeout)
    assert not res.ok, "the fuzzer found nothing wrong in a broken API"
    assert res.reproducer is not None and res.reproducer.exists()
    again = subprocess.run([str(res.fuzzer), f"-timeout={timeout}", str(res.reproducer)], capture_output=True,
                           text=True, check=False)
    assert again.returncode != 0  # the reproducer reproduces
    return res


def _edit_contract(monkeypatch, old, new):
    _with_template(monkeypatch, lambda s: s.replace(old, new), "contract.c.j2")


@needs_libfuzzer
@pytest.mark.parametrize("name", ["paper-known", "nmpc-detumble-m4f", "ekf-rigid-body"])
def test_the_oracle_catches_the_state_written_before_an_error_return(monkeypatch, work, name):
    _edit_contract(monkeypatch, ENTRY_ERROR, ENTRY_ERROR.replace(
        "{\n", "{\n        (void)memset((void *)state, 0xff, sizeof *state);\n", 1))
    res = _caught(work, name)
    assert "contract violation" in res.violation and "changed" in res.violation, res.violation


@needs_libfuzzer
def test_the_oracle_catches_an_estimator_that_does_not_check_its_torque_input(monkeypatch, work):
    """The estimator's step takes the torque applied over the last sample: without its finiteness check a NaN
    torque gets a later code than RBSTEER_ERR_X (or none)."""
    check = "    if (finite_all(tau, NU) == 0) {\n        return RBSTEER_ERR_X;\n    }\n"
    _with_template(monkeypatch, lambda s: s.replace(check, "    (void)tau;\n"), "estimator.c.j2")
    res = _caught(work, "ekf-rigid-body")
    assert "contract violation" in res.violation, res.violation


@needs_libfuzzer
def test_the_oracle_catches_a_nonzero_torque_on_error(monkeypatch, work):
    _edit_contract(monkeypatch, "        zero({{ o.out }}, {{ o.n }});\n",
                   "        zero({{ o.out }}, {{ o.n }});\n        {{ o.out }}[0] = (rbsteer_real)1;\n")
    res = _caught(work, "paper-known")
    assert "an output not zero on error" in res.violation, res.violation


@needs_libfuzzer
def test_the_oracle_catches_heap_use(monkeypatch, work):
    _edit_contract(monkeypatch, "#include <string.h>\n", "#include <stdlib.h>\n#include <string.h>\n")
    _edit_contract(monkeypatch, "    pack(params, v);\n",  # volatile: a malloc freed at once is optimised away
                   "    {\n        void *volatile m = malloc(8);\n        free(m);\n    }\n    pack(params, v);\n")
    res = _caught(work, "paper-known")
    assert "used the heap" in res.violation, res.violation


@needs_libfuzzer
def test_the_oracle_catches_a_step_that_does_not_return(monkeypatch, work):
    """A loop on an input the checks accept (x1 > 1e6): libFuzzer's -timeout ends the input, as a violation."""
    spin = ("    {\n        volatile int spin = 1;\n        while ((spin != 0) && (x[0] > (rbsteer_real)1e6)) {\n"
            "        }\n    }\n")
    _edit_contract(monkeypatch, "        return fail({{ outputs }}, rc);\n    }\n",
                   "        return fail({{ outputs }}, rc);\n    }\n" + spin)
    res = _caught(work, "paper-known", timeout=2)
    assert "ALARM: working on the last Unit for" in res.violation, res.violation


@needs_libfuzzer
def test_the_command_prints_each_target_and_exits_1_on_a_violation(monkeypatch, tmp_path, capsys):
    work = tmp_path / "work"
    assert main(["fuzz", "--design", "smooth-steering", "--seconds", "1", "--work", str(work)]) == 0
    out = capsys.readouterr().out
    assert "smooth-steering (double):" in out and "exec/s" in out and "no violation" in out
    assert (work / "smooth-steering-double" / "corpus").is_dir()
    _edit_contract(monkeypatch, "        zero({{ o.out }}, {{ o.n }});\n",
                   "        zero({{ o.out }}, {{ o.n }});\n        {{ o.out }}[0] = (rbsteer_real)1;\n")
    assert main(["fuzz", "--design", "smooth-steering", "--seconds", "30", "--work", str(tmp_path / "bad")]) == 1
    out = capsys.readouterr().out
    assert "VIOLATION: rbsteer-fuzz: contract violation:" in out and "reproducer: " in out


def test_without_libfuzzer_the_command_says_what_is_missing_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(harness.fuzz, "_clang", lambda: None)
    harness.fuzz.fuzz_refusal.cache_clear()
    try:
        assert main(["fuzz", "--design", "paper-known", "--seconds", "1"]) == 2
    finally:
        harness.fuzz.fuzz_refusal.cache_clear()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs clang" in err


def test_a_missing_libfuzzer_runtime_is_named(monkeypatch, tmp_path):
    """clang there, its runtime not (Debian's clang without libclang-rt-dev): the refusal names the archive."""
    fake = tmp_path / "clang"
    fake.write_text("#!/bin/sh\necho '/usr/bin/ld: cannot find /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/"
                    "libclang_rt.fuzzer-x86_64.a: No such file or directory' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(harness.fuzz, "_clang", lambda: str(fake))
    harness.fuzz.fuzz_refusal.cache_clear()
    try:
        why = fuzz_refusal()
    finally:
        harness.fuzz.fuzz_refusal.cache_clear()
    assert "libclang_rt.fuzzer-x86_64.a is missing" in why and "libclang-rt-dev" in why


def test_bench_fuzz_seconds_0_skips_the_section():
    from harness.fuzz import bench_section

    sec = bench_section([builtin("paper-known")], 0)
    assert sec.rows == [] and sec.text == "" and sec.json == {"rows": [], "skipped": None}


@needs_libfuzzer
def test_bench_reports_each_targets_executions_per_second():
    from harness.fuzz import bench_section

    sec = bench_section([builtin("paper-known")], 1)
    (row,) = sec.rows
    assert row["design"] == "paper-known" and row["program"] == "fuzz_closed_form.c" and row["exec_per_s"] > 0
    assert row["violation"] is None and "| paper-known | fuzz_closed_form.c |" in sec.text


@needs_libfuzzer
def test_an_object_built_for_the_same_c_elsewhere_is_reused_and_a_change_rebuilds_it(monkeypatch, tmp_path):
    """The objects are keyed by what they are compiled from, not by the folder: a second build in another folder
    compiles nothing (it links), and a changed template compiles the API's file again."""
    calls = []
    build = harness.fuzz._build
    monkeypatch.setattr(harness.fuzz, "_build", lambda cmd, what, cwd=None: (calls.append(what.name),
                                                                            build(cmd, what, cwd)))
    d, objects = builtin("paper-known"), tmp_path / "objects"
    first = harness.fuzz.build_fuzzer(d, fuzz_target(d), "double", tmp_path / "a", objects)
    assert sorted(calls) == sorted(["rbs_paper_known.c", "rbs_paper_known_casadi.c", "fuzz_closed_form.c", "fuzzer"])
    calls.clear()
    again = harness.fuzz.build_fuzzer(d, fuzz_target(d), "double", tmp_path / "b", objects)
    assert calls == ["fuzzer"] and again != first and again.exists()
    for obj in objects.glob("rbs_paper_known*.o"):  # no folder of the build in an object
        assert str(tmp_path).encode() not in obj.read_bytes(), obj
    calls.clear()
    _edit_contract(monkeypatch, "        zero({{ o.out }}, {{ o.n }});\n",
                   "        zero({{ o.out }}, {{ o.n }});\n        {{ o.out }}[0] = (rbsteer_real)1;\n")
    harness.fuzz.build_fuzzer(d, fuzz_target(d), "double", tmp_path / "c", objects)
    assert calls == ["rbs_paper_known.c", "fuzzer"]


def test_the_objects_are_kept_in_the_cache_folder_unless_the_cache_is_off(monkeypatch, tmp_path):
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    assert harness.fuzz.objects_folder(tmp_path / "work") == tmp_path / "cache" / "fuzz-objects"
    monkeypatch.setenv("RBSTEER_CACHE", "off")
    assert harness.fuzz.objects_folder(tmp_path / "work") == tmp_path / "work" / "objects"


@needs_libfuzzer
def test_two_builders_of_the_same_target_compile_each_object_once(monkeypatch, tmp_path):
    """Two builds at once into one objects folder (two test processes, two runs sharing the cache folder): the
    second waits on the first's lock and links what it compiled."""
    import threading

    calls = []
    build = harness.fuzz._build
    monkeypatch.setattr(harness.fuzz, "_build", lambda cmd, what, cwd=None: (calls.append(what.name),
                                                                            build(cmd, what, cwd)))
    d, objects = builtin("smooth-steering"), tmp_path / "objects"
    threads = [threading.Thread(target=harness.fuzz.build_fuzzer, args=(d, fuzz_target(d), "double",
                                                                        tmp_path / w, objects)) for w in "ab"]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(calls) == sorted(["rbs_smooth_steering.c", "rbs_smooth_steering_casadi.c", "fuzz_closed_form.c",
                                    "fuzzer", "fuzzer"])
    assert (tmp_path / "a" / "fuzzer").exists() and (tmp_path / "b" / "fuzzer").exists()


@needs_libfuzzer
def test_a_damaged_object_in_the_cache_is_built_again_not_trusted(tmp_path):
    d, objects = builtin("paper-known"), tmp_path / "objects"
    harness.fuzz.build_fuzzer(d, fuzz_target(d), "double", tmp_path / "a", objects)
    (api,) = objects.glob("rbs_paper_known-*.o")
    api.write_bytes(b"not an object")
    exe = harness.fuzz.build_fuzzer(d, fuzz_target(d), "double", tmp_path / "b", objects)
    assert api.read_bytes()[:4] == b"\x7fELF"
    assert harness.fuzz.run_fuzzer(exe, tmp_path / "corpus", tmp_path / "crashes", runs=1000).ok

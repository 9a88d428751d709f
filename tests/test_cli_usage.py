"""The command line as users type it: values that start with '-', one-line usage errors, --version."""

import json
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

import rbsteer
from design.errors import DesignError
from design.loader import load_design
from harness.bench import bench_design
from rbsteer.cli import main, parse_args

PK = ["--design", "paper-known"]
RATE_DAMPER = str(Path(__file__).parent / "designs" / "rate_damper.py")


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("rbsteer: error: ") and err.count("\n") == 1, err
    assert "usage:" not in err and "Traceback" not in err
    return err.removeprefix("rbsteer: error: ").rstrip("\n")


@pytest.mark.parametrize("argv, dest, value", [
    (["simulate", *PK, "--x0", "-0.4,0.6,0.3"], "x0", "-0.4,0.6,0.3"),
    (["simulate", *PK, "--xi0", "-0.1,0.2"], "xi0", "-0.1,0.2"),
    (["simulate", *PK, "--inertia", "-900,800,600"], "inertia", "-900,800,600"),
    (["simulate", *PK, "--gains", "-k1=2"], "gains", "-k1=2"),
    (["simulate", *PK, "--t-final", "-1"], "t_final", -1.0),
    (["simulate", *PK, "--t-f", "-1"], "t_final", -1.0),  # an abbreviation, as argparse allows
    (["simulate", *PK, "--x0=-0.4,0.6,0.3"], "x0", "-0.4,0.6,0.3"),
    (["simulate", "--design", "-odd.py"], "design", "-odd.py"),
    (["sweep", *PK, "--radius", "-0.5"], "radius", -0.5),
    (["sweep", *PK, "--dt", "-1e-3"], "dt", -1e-3),
    (["verify", "--design", "-odd.py", "--design", "paper-known"], "design", ["-odd.py", "paper-known"]),
])
def test_values_starting_with_a_dash_are_read_as_written(argv, dest, value):
    assert getattr(parse_args(argv), dest) == value


def test_negative_x0_runs(capsys):
    assert main(["simulate", *PK, "--x0", "-0.4,0.6,0.3", "--t-final", "0.5"]) == 0
    assert capsys.readouterr().out.startswith("paper-known, continuous, t = 0.5 s")


@pytest.mark.parametrize("argv, message", [
    (["simulate", *PK, "--t-final", "-1"], "--t-final must be > 0 s, got -1.0"),
    (["simulate", *PK, "--dt", "-1", "--mode", "sampled"], "--dt must be > 0 s, got -1.0"),
    (["simulate", *PK, "--x0", "-0.4,0.6"], "--x0 needs 3 numbers, got 2 in '-0.4,0.6'"),
    (["simulate", *PK, "--inertia", "-900,800,600"], "parameter j1 = -900.0 kg m^2 must be > 0"),
    (["sweep", *PK, "--radius", "-1"], "--radius must be > 0, got -1.0"),
    (["verify", "--design", "-missing.py"], "design file -missing.py does not exist"),
])
def test_negative_values_reach_our_validation(capsys, argv, message):
    assert main(argv) == 2
    assert one_line_error(capsys) == message


@pytest.mark.parametrize("argv, message", [
    ([], "the following arguments are required: command"),
    (["no-such-command"], "argument command: invalid choice: 'no-such-command'"),
    (["verify", "--bogus"], "unrecognized arguments: --bogus"),
    (["simulate"], "the following arguments are required: --design"),
    (["simulate", "--design", "--x0", "1,2,3"], "argument --design: expected one argument"),
    (["simulate", *PK, "--mode", "fast"], "argument --mode: invalid choice: 'fast'"),
    (["generate", "--method", "rk5"], "argument --method: invalid choice: 'rk5'"),
    (["simulate", *PK, "--t-final", "soon"], "argument --t-final: invalid float value: 'soon'"),
    (["harness", "--real", "half"], "argument --real: invalid choice: 'half'"),
])
def test_usage_errors_are_one_line_exit_2(capsys, argv, message):
    assert main(argv) == 2
    assert one_line_error(capsys).startswith(message)


@pytest.mark.parametrize("argv, message", [
    (["sweep", *PK, "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["sweep", *PK, "--seed", "one"], "--seed must be an integer, got 'one'"),
    (["sweep", *PK, "--samples", "0"], "--samples must be >= 1, got 0"),
    (["sweep", *PK, "--samples", "2.5"], "--samples must be an integer, got '2.5'"),
    (["bench", "--calls", "0"], "--calls must be >= 1, got 0"),
    (["bench", "--runs", "0"], "--runs must be >= 1, got 0"),
    (["bench", "--runs", "65"], "--runs must be <= 64, got 65"),
    (["bench", "--latency-runs", "-1"], "--latency-runs must be >= 0, got -1"),
    (["bench", "--soak-episodes", "-1"], "--soak-episodes must be >= 0, got -1"),
    (["bench", "--fuzz-seconds", "-1"], "--fuzz-seconds must be >= 0, got -1"),
    (["bench", "--flight-runs", "-1"], "--flight-runs must be >= 0, got -1"),
    (["fuzz", "--seconds", "0"], "--seconds must be >= 1, got 0"),
])
def test_integer_options_are_checked_while_parsing(capsys, argv, message):
    assert main(argv) == 2
    assert one_line_error(capsys) == message


def test_console_script_usage_error_is_one_line():
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "sweep", *PK, "--seed", "-1"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == "rbsteer: error: --seed must be >= 0, got -1\n"


@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"], ["bench", "-h"]])
def test_help_still_prints_and_exits_0(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rbsteer") and "options:" in out


def test_version_from_the_package_metadata(capsys):
    assert rbsteer.__version__ == version("rbsteer")
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"rbsteer {version('rbsteer')}\n"


def test_generate_a_design_file_needs_out(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # generated_c/ is relative: never the repository's here
    assert main(["generate", "--design", RATE_DAMPER]) == 2
    assert "pass --out DIR" in one_line_error(capsys)
    assert main(["generate", "--design", "paper-known", "--design", RATE_DAMPER, "--check"]) == 2
    assert "design rate-damper is from a file" in one_line_error(capsys)
    assert not (tmp_path / "generated_c").exists()
    assert main(["generate", "--design", RATE_DAMPER, "--out", "mine"]) == 0
    assert (tmp_path / "mine" / "rbs_rate_damper.h").is_file()
    assert main(["generate", "--design", "paper-known"]) == 0  # built-ins alone keep the default
    assert (tmp_path / "generated_c" / "rbs_paper_known.h").is_file()


@pytest.mark.parametrize("name", ["paper-known", "smooth_steering"])
def test_a_design_file_named_like_a_builtin_is_refused(tmp_path, capsys, name):
    text = Path(RATE_DAMPER).read_text().replace('name="rate-damper"', f'name="{name}"')
    path = tmp_path / "impostor.py"
    path.write_text(text)
    builtin = name.replace("_", "-")
    with pytest.raises(DesignError, match=f"name '{name}' clashes with the built-in design {builtin}"):
        load_design(str(path))
    assert main(["generate", "--design", str(path)]) == 2
    assert f"clashes with the built-in design {builtin}" in one_line_error(capsys)


FAST_BENCH = ["--calls", "1000", "--runs", "1", "--no-callgrind", "--latency-runs", "0", "--campaign-runs", "0",
              "--fuzz-seconds", "0", "--flight-runs", "0"]
NO_REFERENCE = "harness/reference.c has no hand-written law for rate-damper"


@pytest.mark.c
def test_bench_a_design_file_without_reference(capsys):
    assert main(["bench", "--design", RATE_DAMPER, *FAST_BENCH]) == 0
    out = capsys.readouterr().out
    for impl in ("(a) generated API step", "(b) raw CasADi call", "(c) SymPy codegen + CSE"):
        assert out.count(impl) == 2  # rk4 and euler
    assert out.count(f"(d) hand-written reference   absent: {NO_REFERENCE}") == 2
    assert "(d) worst" not in out  # the check line names only the rows that ran
    assert main(["bench", "--design", RATE_DAMPER, *FAST_BENCH, "--json"]) == 0
    results = json.loads(capsys.readouterr().out)["results"]
    assert [r["method"] for r in results] == ["rk4", "euler"]
    for r in results:
        assert [row["impl"] for row in r["rows"]] == ["a", "b", "c"]
        assert r["absent"] == {"d": NO_REFERENCE}


@pytest.mark.c
def test_bench_stand_in_for_a_design_with_controller_state(tmp_path):
    """With a controller state, SymPy's function has the reference's signature (the other branch)."""
    path = tmp_path / "integrator.py"
    path.write_text(Path(RATE_DAMPER).read_text().replace('name="rate-damper"', 'name="damper-integrator"')
                    .replace("xi_names=(),\n    xi0=(),", 'xi_names=("s",),\n    xi0=(0.1,),')
                    .replace("update=lambda x, xi, p: (),", "update=lambda x, xi, p: (-xi[0],),")
                    .replace('error_names=("x1", "x2"),', 'error_names=("x1", "x2", "s"),')
                    .replace("return (x[0], x[1])", "return (x[0], x[1], xi[0])")
                    .replace('"(x1**2 + x2**2)/2"', '"(x1**2 + x2**2 + s**2)/2"')
                    .replace('"-c*x1**2 - c*x2**2"', '"-c*x1**2 - c*x2**2 - s**2"'))
    res = bench_design(load_design(str(path)), "euler", tmp_path / "work", calls=1000, runs=1, callgrind=False)
    assert [row.impl for row in res.rows] == ["a", "b", "c"]
    assert res.absent == {"d": "harness/reference.c has no hand-written law for damper-integrator"}
    assert "(c) worst" in res.check and "(d)" not in res.check

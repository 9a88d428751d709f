"""Property-based (Hypothesis): whatever the command line or a design file holds, rbsteer answers in
one line, exits 2 for bad input, and never shows a traceback."""

import contextlib
import importlib
import io
import os
import tempfile
import textwrap
from pathlib import Path
from unittest import mock

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rbsteer.simulate as simulate_module
from design.library import ALL, BUILTIN
from rbsteer.cli import build_parser, main

COMMANDS = ("verify", "generate", "harness", "build", "simulate", "figures", "sweep", "bench")
RUNNERS = tuple(importlib.import_module(f"rbsteer.commands.{c}") for c in COMMANDS)
RATE_DAMPER = (Path(__file__).parent / "designs" / "rate_damper.py").read_text()
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _option_strings() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sorted({s for p in [parser, *sub.choices.values()] for a in p._actions for s in a.option_strings})


OPTIONS = _option_strings()


class Ran(Exception):
    """Raised by a stubbed command: the arguments were accepted and the command would have run."""


def run(argv) -> tuple[int | str, str, str]:
    """main(argv): (exit status, or "ran" if it reached a stubbed command; stdout; stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except Ran:
            code = "ran"
    return code, out.getvalue(), err.getvalue()


def assert_one_line_usage_error(code, err):
    assert code == 2, (code, err)
    assert err.startswith("rbsteer: error: ") and err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "usage:" not in err


def _stub(*args, **options):
    raise Ran


# --- the command line ------------------------------------------------------------------------------

value = st.one_of(
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["", "-", "--", "-1", "nan", "inf", "1e308", "1,2,3", "-0.4,0.6,0.3", "k=1,k=2", "a=b"]),
)
token = st.one_of(
    st.sampled_from(COMMANDS), st.sampled_from(OPTIONS), value,
    st.tuples(st.sampled_from(OPTIONS), value).map(lambda t: f"{t[0]}={t[1]}"),
)


@SETTINGS
@given(argv=st.lists(token, max_size=8))
def test_any_command_line_parses_or_is_one_line_exit_2(argv):
    with contextlib.ExitStack() as stack:
        for module in RUNNERS:
            stack.enter_context(mock.patch.object(module, "run", _stub))
        code, out, err = run(argv)
    if code == "ran":
        assert err == ""
    elif code == 0:  # --help or --version
        assert err == "" and out.startswith(("usage: rbsteer", "rbsteer "))
    else:
        assert_one_line_usage_error(code, err)


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-5, 10**4).map(str),
                    st.sampled_from(["0", "-0", "1e-300", "5e-324", "1e308", "", " ", "1e12"]))
vector = st.one_of(st.lists(numbers, max_size=5).map(",".join), st.text(max_size=15))
gains = st.one_of(
    st.lists(st.tuples(st.sampled_from(["c1", "c2", "k", "k1", "", " c1"]), numbers), max_size=4)
    .map(lambda items: ",".join(f"{n}={v}" for n, v in items)),
    st.text(max_size=15),
)


@SETTINGS
@given(design=st.sampled_from(list(BUILTIN)), mode=st.sampled_from(["continuous", "sampled"]),
       opts=st.fixed_dictionaries({}, optional={"--x0": vector, "--xi0": vector, "--inertia": vector,
                                                "--gains": gains, "--t-final": numbers, "--dt": numbers}))
def test_any_simulate_values_run_or_are_one_line_exit_2(design, mode, opts):
    argv = ["simulate", "--design", design, "--mode", mode]
    for name, text in opts.items():
        argv.append(f"{name}={text}")
    with mock.patch.object(simulate_module, "simulate", _stub):  # validated setups stop here
        code, out, err = run(argv)
    if code != "ran":
        assert_one_line_usage_error(code, err)


# --- design files ----------------------------------------------------------------------------------

message = st.text(max_size=40)
exceptions = st.sampled_from(["ValueError", "TypeError", "KeyError", "RuntimeError", "ZeroDivisionError",
                              "AssertionError", "StopIteration", "RecursionError", "MemoryError", "OSError",
                              "Exception", "BaseException", "GeneratorExit", "KeyboardInterrupt", "SystemExit",
                              "ImportError", "UnicodeError", "NotImplementedError"])
junk = st.one_of(st.none(), st.integers(), st.text(max_size=10), st.floats(), st.lists(st.integers(), max_size=3),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _raising(exc, msg):
    return f"raise {exc}({msg!r})\n"


bad_file = st.one_of(
    st.text(max_size=200),
    st.builds(_raising, exceptions, message),
    st.builds(lambda exc, msg: f"def design():\n    raise {exc}({msg!r})\n", exceptions, message),
    st.builds(lambda code: f"import sys\nsys.exit({code!r})\n", st.one_of(junk, st.integers(-300, 300))),
    st.builds(lambda v: f"design = {v!r}\n", junk),
    st.builds(lambda v: f"def design():\n    return {v!r}\n", junk),
    st.builds(lambda inner, msg: textwrap.dedent(f"""\
        class Broken(Exception):
            def __str__(self):
                raise {inner}({msg!r})
        raise Broken()
        """), exceptions, message),
    st.builds(lambda name: RATE_DAMPER.replace('    name="rate-damper",', f"    name={name!r},"),
              st.sampled_from(["paper-known", "paper_known", "smooth_steering", "", "two words", "new\nline", 3])),
    st.builds(lambda field: RATE_DAMPER.replace("    xi0=(),\n", f"    xi0=(),\n    {field},\n"), st.sampled_from([
        "t_final=-1.0", "t_final=float('nan')", "t_final='long'", "x0=(1.0,)", "x0='abc'", "paper='unknown'",
        "paper='known'", "claims=('no-such-claim',)", "claims=()", "units=(('nothing', 'm'),)", "law_params=('q',)",
        "xi_doc=('one',)", "plant=3", "gains=(3,)", "vdot='-c*x1**2'", "V='0'", "V='x1**2'", "vdot='x9'"])),
    st.sampled_from(["import a_module_that_is_not_there\n", "def f():\n    return f()\nf()\n",
                     "while True:\n    pass\n", "from design import Design\ndesign = Design()\n",
                     "design = lambda: design()\n", "import os, signal\nos.kill(os.getpid(), signal.SIGALRM)\n"]),
)


@SETTINGS
@given(source=st.one_of(bad_file, st.binary(max_size=100)))
def test_any_bad_design_file_is_one_line_exit_2(source):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad_design.py"
        if isinstance(source, bytes):
            path.write_bytes(source)
        else:
            path.write_text(source, encoding="utf-8")
        code, out, err = run(["verify", "--design", str(path), "--load-timeout", "0.5"])
    assert_one_line_usage_error(code, err)
    assert err.startswith(f"rbsteer: error: design file {path}")


@SETTINGS
def _not_a_design_name(s: str) -> bool:
    """Not a name the command line accepts as a built-in: every design of the one registry."""
    return s not in ALL


def test_drawn_names_exclude_every_builtin():
    # Hypothesis draws the string constants of the code under test, so it does draw every built-in name
    assert not any(_not_a_design_name(name) for name in ALL)


@given(name=st.text(max_size=300).filter(_not_a_design_name))
def test_any_design_name_is_one_line_exit_2(name):
    with tempfile.TemporaryDirectory() as tmp:
        here = os.getcwd()
        os.chdir(tmp)
        try:
            code, out, err = run(["verify", f"--design={name}"])
        finally:
            os.chdir(here)
    assert_one_line_usage_error(code, err)

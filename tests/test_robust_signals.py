"""Signals and exits mean what they say; every error is one line; resources are bounded.

Interrupts are sent by the test itself at a fixed point (a hook inside the run),
never on a timer.
"""

import gc
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import casadi as ca
import pytest

import rbsteer.simulate as simulate_module
from design.errors import DesignError, RbsteerError
from design.library import builtin
from design.loader import DEFAULT_LOAD_TIMEOUT, load_design
from rbsteer.cli import main, parse_args
from rbsteer.simulate import MAX_SAMPLES, make_setup, parse_gains

PK = ["--design", "paper-known"]
RATE_DAMPER = Path(__file__).parent / "designs" / "rate_damper.py"


def one_line_error(capsys) -> str:
    captured = capsys.readouterr()
    err = captured.err
    assert err.startswith("rbsteer: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and "usage:" not in err
    return err.removeprefix("rbsteer: error: ").rstrip("\n")


def user_file(tmp_path, text: str, name: str = "user_design.py") -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


# --- a design file's exits and exceptions are bad input ------------------------------------------

@pytest.mark.parametrize("body, message", [
    ("import sys\nsys.exit(0)\n", "called sys.exit(0) while loading"),
    ("import sys\nsys.exit()\n", "called sys.exit() while loading"),
    ("raise SystemExit('bye')\n", "called sys.exit(...) while loading"),
    ("def design():\n    raise SystemExit(0)\n", "called sys.exit(0) while loading"),
    ("raise KeyboardInterrupt\n", "raised KeyboardInterrupt (a design file must not)"),
    ("def design():\n    raise KeyboardInterrupt\n", "design() raised KeyboardInterrupt"),
    ("class E(Exception):\n    def __str__(self):\n        raise ValueError('no')\nraise E()\n",
     "raised E: (its message cannot be printed: its __str__ raised)"),
    ("class E(Exception):\n    def __str__(self):\n        raise SystemExit(0)\nraise E()\n",
     "raised E: (its message cannot be printed: its __str__ raised)"),
    ("raise ValueError('one\\ntwo\\nthree')\n", "raised ValueError: one / two / three"),
    ("raise GeneratorExit\n", "raised GeneratorExit"),
])
def test_a_design_files_exit_or_exception_is_one_line_exit_2(tmp_path, capsys, body, message):
    path = user_file(tmp_path, body)
    assert main(["verify", "--design", path]) == 2
    assert message in one_line_error(capsys)


def test_a_design_files_exit_is_exit_2_in_a_real_process(tmp_path):
    path = user_file(tmp_path, "import sys\nsys.exit(0)\n")
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "verify", "--design", path],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == f"rbsteer: error: design file {path} called sys.exit(0) while loading: a design file " \
                         "must define `design`, not exit\n"


def test_ctrl_c_while_a_design_file_loads_interrupts(tmp_path, capsys):
    # the file sends itself SIGINT: a real Ctrl-C, not a KeyboardInterrupt of its own
    path = user_file(tmp_path, "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(30)\n")
    t0 = time.monotonic()
    assert main(["verify", "--design", path]) == 130
    assert capsys.readouterr().err == "rbsteer: interrupted\n"
    assert time.monotonic() - t0 < 20


def test_a_module_beside_the_design_file_imports(tmp_path, capsys):
    (tmp_path / "my_gains.py").write_text('from design import Gain\nDAMPING = Gain("c", 3.0, doc="damping")\n')
    text = RATE_DAMPER.read_text().replace("from design import Design, Gain",
                                           "from design import Design\nfrom my_gains import DAMPING")
    text = text.replace('gains=(Gain("c", 2.0, doc="damping rate", unit="1/s"),)', "gains=(DAMPING,)")
    assert "DAMPING," in text
    path = user_file(tmp_path, text, "damper_with_helper.py")
    d = load_design(path)
    assert d.default_gains == {"c": 3.0}
    assert str(tmp_path) not in sys.path and "my_gains" not in sys.modules  # nothing left behind
    assert main(["simulate", "--design", path, "--t-final", "0.5"]) == 0
    assert capsys.readouterr().out.startswith("rate-damper, continuous, t = 0.5 s")


# --- time limits ----------------------------------------------------------------------------------

@pytest.mark.parametrize("body", [
    "while True:\n    pass\n",
    # catches the first alarm, then finishes: still refused
    "try:\n    while True:\n        pass\nexcept BaseException:\n    pass\n",
    "import time\ntime.sleep(3600)\n",
    "def design():\n    while True:\n        pass\n",
])
def test_a_design_file_that_never_finishes_times_out(tmp_path, capsys, body):
    path = user_file(tmp_path, body, "forever.py")
    t0 = time.monotonic()
    assert main(["verify", "--design", path, "--load-timeout", "0.3"]) == 2
    assert one_line_error(capsys) == f"design file {path} did not finish loading within 0.3 s (--load-timeout)"
    assert time.monotonic() - t0 < 15
    assert signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, None)  # the alarm is put back
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


STUBBORN = """\
import os, signal, time
while True:  # swallows every exception, forever
    try:
        while True:
            pass
    except BaseException:
        pass
"""


def test_a_design_file_that_swallows_every_alarm_is_given_up_on(tmp_path):
    path = user_file(tmp_path, STUBBORN, "stubborn.py")
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "verify", "--design", path, "--load-timeout", "0.3"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == f"rbsteer: error: design file {path} did not finish loading within 0.3 s (--load-timeout) " \
                         "and did not stop when told to\n"
    assert time.monotonic() - t0 < 60


def test_a_second_ctrl_c_ends_code_that_swallowed_the_first(tmp_path):
    # the file sends itself SIGINT twice and swallows what it can; the second one ends the command
    text = STUBBORN.replace("while True:  # swallows every exception, forever",
                            "for _ in range(2):\n    try:\n        os.kill(os.getpid(), signal.SIGINT)\n"
                            "        time.sleep(5)\n    except BaseException:\n        pass\nwhile True:")
    path = user_file(tmp_path, text, "swallows_ctrl_c.py")
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "verify", "--design", path, "--load-timeout", "100"],
                         capture_output=True, text=True, timeout=120)
    assert (run.returncode, run.stdout, run.stderr) == (130, "", "rbsteer: interrupted\n")


def test_the_default_load_timeout_is_stated_and_applies(tmp_path):
    assert DEFAULT_LOAD_TIMEOUT == 30.0
    for command in (["verify"], ["generate"], ["harness"], ["bench"], ["simulate", *PK], ["sweep", *PK]):
        assert parse_args(command).load_timeout == DEFAULT_LOAD_TIMEOUT
    with pytest.raises(DesignError, match="within 0.2 s"):
        load_design(user_file(tmp_path, "while True:\n    pass\n"), timeout=0.2)


def test_a_file_that_loads_in_time_is_unaffected_by_the_limit():
    assert load_design(str(RATE_DAMPER), timeout=DEFAULT_LOAD_TIMEOUT).name == "rate-damper"
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_a_bad_load_timeout_is_a_usage_error(capsys, value):
    assert main(["verify", "--load-timeout", value]) == 2
    assert one_line_error(capsys).startswith("--load-timeout must be")


# --- interrupts during a run ----------------------------------------------------------------------

class _SigintOnEval(ca.Callback):
    """A CasADi function that sends this process SIGINT when CasADi evaluates it, as a Ctrl-C
    during CVODES reaches CasADi: CasADi turns the KeyboardInterrupt into a RuntimeError."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("sigint_on_eval", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        os.kill(os.getpid(), signal.SIGINT)
        return [arg[0]]


def test_ctrl_c_during_cvodes_exits_130_not_cvodes_failed(monkeypatch, capsys):
    real = ca.integrator
    calls = []

    def integrator(*args, **kw):
        F = real(*args, **kw)
        cb = _SigintOnEval()
        x = ca.MX.sym("x", F.size1_in(0))
        wrapped = ca.Function("interrupted", [x], [F(x0=cb(x))["xf"]], ["x0"], ["xf"])
        calls.append(cb)
        return wrapped

    monkeypatch.setattr(simulate_module.ca, "integrator", integrator)
    with pytest.raises(RbsteerError, match="CVODES failed"):  # what the library makes of it, unaided
        simulate_module.simulate(make_setup(builtin("paper-known"), t_final=0.5))
    assert main(["simulate", *PK, "--t-final", "0.5"]) == 130
    captured = capsys.readouterr()
    assert captured.err == "rbsteer: interrupted\n" and captured.out == ""
    assert len(calls) == 2


def test_an_interrupt_swallowed_by_a_finaliser_still_exits_130(monkeypatch, capsys):
    real = simulate_module.simulate

    class SigintWhenCollected:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)  # raised inside __del__: Python cannot pass it on

    def simulate(setup):
        traj = real(setup)
        obj = SigintWhenCollected()
        obj.cycle = obj
        del obj
        gc.collect()
        return traj

    monkeypatch.setattr(simulate_module, "simulate", simulate)
    assert main(["simulate", *PK, "--t-final", "0.5"]) == 130
    assert capsys.readouterr().err == "rbsteer: interrupted\n"  # no "Exception ignored in ..."


def test_signal_handlers_are_put_back_after_main(capsys):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    main(["verify", "--design", "no-such-design"])
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    capsys.readouterr()


def test_a_closed_stdout_ends_quietly():
    read, write = os.pipe()
    os.close(read)  # the reader has gone, as with `| head -c 600` once it has its bytes
    try:
        run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "sweep", *PK, "--samples", "4",
                              "--t-final", "0.2", "--json"], stdout=write, stderr=subprocess.PIPE, timeout=300)
    finally:
        os.close(write)
    assert run.stderr == b"" and run.returncode == 141


# --- one line each --------------------------------------------------------------------------------

def test_a_300_character_file_name_is_one_line(capsys, tmp_path):
    long = str(tmp_path / ("a" * 300 + ".py"))
    assert main(["verify", "--design", long]) == 2
    assert one_line_error(capsys).endswith(": File name too long")
    assert main(["simulate", *PK, "--t-final", "0.2", "--csv", str(tmp_path / ("b" * 300 + ".csv"))]) == 2
    assert one_line_error(capsys).endswith("File name too long")


def test_a_multi_line_error_message_is_one_line(capsys, monkeypatch):
    import rbsteer.commands.verify as verify_command

    def fail(**options):
        raise RbsteerError("first\nsecond\n\nthird")

    monkeypatch.setattr(verify_command, "run", fail)
    assert main(["verify"]) == 2
    assert one_line_error(capsys) == "first / second / third"


def test_a_huge_gain_leaks_no_casadi_warning(capsys):
    assert main(["simulate", "--design", "smooth-steering", "--gains", "k=1e308", "--t-final", "1"]) == 2
    assert one_line_error(capsys).startswith("CVODES failed on this run")


def test_an_unwritable_place_is_one_line(capsys, tmp_path):
    assert main(["simulate", *PK, "--t-final", "0.2", "--csv", str(tmp_path / "no" / "such" / "x.csv")]) == 2
    assert one_line_error(capsys).endswith("No such file or directory")


# --- refused values -------------------------------------------------------------------------------

def test_a_gain_given_twice_is_refused(capsys):
    d = builtin("smooth-steering")
    with pytest.raises(RbsteerError, match="gives k twice"):
        parse_gains("k=1,k=2", d)
    assert parse_gains("k=1", d)["k"] == 1.0 and parse_gains("k=3", d)["k"] == 3.0
    assert main(["simulate", "--design", "smooth-steering", "--gains", "k=1, k=2"]) == 2
    assert one_line_error(capsys) == "--gains gives k twice in 'k=1, k=2'"


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e-3x"])
def test_sweep_tol_out_of_range_is_refused(capsys, value):
    assert main(["sweep", *PK, f"--tol={value}"]) == 2
    assert one_line_error(capsys).startswith("--tol must be")


# --- bounded resources ----------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [["--t-final", "1e12"], ["--dt", "1e-9"], ["--dt", "1e-300"], ["--dt", "5e-324"]])
def test_a_sampled_run_over_the_sample_limit_is_refused_at_once(capsys, extra):
    t0 = time.monotonic()
    assert main(["simulate", *PK, "--mode", "sampled", *extra]) == 2
    assert f"a sampled run takes at most {MAX_SAMPLES:,}" in one_line_error(capsys)
    assert time.monotonic() - t0 < 30  # refused before anything is allocated


def test_the_sample_limit_is_the_stated_one():
    d = builtin("paper-known")
    assert make_setup(d, t_final=MAX_SAMPLES * 1e-3, mode="sampled", dt=1e-3).t_final == MAX_SAMPLES * 1e-3
    with pytest.raises(RbsteerError, match="500,000"):
        make_setup(d, t_final=(MAX_SAMPLES + 1) * 1e-3, mode="sampled", dt=1e-3)
    assert make_setup(d, t_final=1e12, mode="continuous").t_final == 1e12  # continuous output is fixed-size


def test_sweep_is_bounded_by_the_same_limit(capsys):
    assert main(["sweep", *PK, "--samples", "1", "--dt", "1e-300"]) == 2
    assert "a sampled run takes at most" in one_line_error(capsys)


# --- found by the Hypothesis tests: design values that got past validation ----------------------

@pytest.mark.parametrize("field, message", [
    ("x0='abc'", "x0 must be finite numbers, got 'abc'"),
    ("x0=(0.1, float('nan'), 0.0)", "x0 must be finite numbers"),
    ("paper='known'", "paper='known' checks the paper's printed derivation, which reads the controller states"),
])
def test_design_values_that_once_gave_a_traceback_are_one_line(tmp_path, capsys, field, message):
    text = RATE_DAMPER.read_text().replace("    xi0=(),\n", f"    xi0=(),\n    {field},\n")
    assert field in text
    path = user_file(tmp_path, text)
    assert main(["verify", "--design", path]) == 2
    assert message in one_line_error(capsys)

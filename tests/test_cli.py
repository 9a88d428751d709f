"""`rbsteer verify`: output formats, exit codes, user design files and bad input."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from design.library import ALL
from rbsteer.cli import main

HERE = Path(__file__).parent
RATE_DAMPER = str(HERE / "designs" / "rate_damper.py")

HEADER = "from design import Design, Gain, RigidBody\n"
GOOD = dict(
    control="lambda x, xi, p: (-p['J23']*x[1]*x[2] - p['c']*x[0], -p['J31']*x[0]*x[2] - p['c']*x[1])",
    update="lambda x, xi, p: ()",
    errors="lambda x, xi, p: (x[0], x[1])",
    V="'(a**2 + b**2)/2'",
    vdot="'-c*a**2 - c*b**2'",
    extra="",
)


def design_file(tmp_path, **over):
    parts = dict(GOOD, **over)
    text = HEADER + textwrap.dedent(f"""
        design = Design(name="t", description="test", xi_names=(), xi0=(),
                        control={parts['control']}, update={parts['update']},
                        error_names=("a", "b"), errors={parts['errors']},
                        V={parts['V']}, vdot={parts['vdot']}, gains=(Gain("c", 1.0),) {parts['extra']})
        """)
    path = tmp_path / "user_design.py"
    path.write_text(text)
    return str(path)


def test_default_table_covers_every_builtin(capsys, with_builtin_verdicts):
    assert main(["verify"]) == 0
    out = capsys.readouterr().out
    for name in ("paper", *ALL):  # the paper's own claims, then every design of the registry
        assert f"== {name} ==" in out
    assert f"requirements held: {len(ALL)}" in out  # the NMPC designs' requirement is torque-bound


def test_json_fields(capsys):
    assert main(["verify", "--design", "paper-known", "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert records and all(set(r) == {"design", "id", "equation", "statement", "verdict", "kind", "condition",
                                      "evidence", "figure"} for r in records)
    assert {"P2", "known-convergence", "vdot"} <= {r["id"] for r in records}


def test_markdown_report(tmp_path, capsys):
    report = tmp_path / "r.md"
    assert main(["verify", "--design", "smooth-steering", "--report", str(report)]) == 0
    text = report.read_text()
    assert text.startswith("# rbsteer verification report")
    assert "$$" in text and "\\dot V_{claimed}" in text


def test_user_design_file(capsys):
    assert main(["verify", "--design", RATE_DAMPER, "--json"]) == 0
    got = {r["id"]: r["verdict"] for r in json.loads(capsys.readouterr().out)}
    # V-dot = -c x1^2 - c x2^2 holds exactly; V ignores x3, whose equilibria x1 = x2 = 0 are a line.
    assert got == {"vdot": "holds", "v-positive": "fails", "convergence": "fails", "larc": "holds-if",
                   "saturation-region": "fails", "sampled": "holds"}


def test_failing_requirement_exits_1(tmp_path, capsys):
    assert main(["verify", "--design", design_file(tmp_path)]) == 0
    capsys.readouterr()
    path = design_file(tmp_path, vdot="'-c*a**2 - 2*c*b**2'")  # wrong: the true V-dot is -c a^2 - c b^2
    assert main(["verify", "--design", path]) == 1
    assert "requirements failing: t:vdot" in capsys.readouterr().out


@pytest.mark.parametrize("over, message", [
    (dict(control="lambda x, xi, p: (x[0], x[1], x[2])"), "control must return 2 components, got 3"),
    (dict(V="lambda e, p: (e[0], e[1])"), "V must be a scalar"),
    (dict(vdot="'-c*a**2 - q*b**2'"), "vdot names unknown symbol(s) q"),
    (dict(control="lambda x, xi, p: (p['zeta'], 0)"), "unknown parameter 'zeta'"),
    (dict(extra=", plant=RigidBody((1, 1, 3))"), "triangle inequality j1 + j2 >= j3"),
    (dict(vdot="'-c*a**2 - c*x3**2'"), "vdot names unknown symbol(s) x3"),
])
def test_bad_design_files_exit_2_with_one_line(tmp_path, capsys, over, message):
    path = design_file(tmp_path, **over)
    code = main(["verify", "--design", path])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_adaptive_law_reading_a_true_coupling_is_refused(tmp_path, capsys):
    path = design_file(tmp_path, extra=", law_params=()")
    assert main(["verify", "--design", path]) == 2
    assert "control/update law reads unknown parameter 'J23'" in capsys.readouterr().err


@pytest.mark.parametrize("text, message", [
    (None, "does not exist"),
    ("x = 1\n", "defines no `design`"),
    ("def broken(:\n", "syntax error at line 1"),
    ("design = 3\n", "`design` is a int, not a Design"),
    ("raise ValueError('boom')\n", "raised ValueError: boom"),
])
def test_bad_files(tmp_path, capsys, text, message):
    path = tmp_path / "d.py"
    if text is not None:
        path.write_text(text)
    assert main(["verify", "--design", str(path)]) == 2
    assert message in capsys.readouterr().err


def test_unknown_name(capsys):
    assert main(["verify", "--design", "no-such-design"]) == 2
    assert "unknown design 'no-such-design'" in capsys.readouterr().err


def test_console_script_prints_no_traceback(tmp_path):
    path = tmp_path / "d.py"
    path.write_text("x = 1\n")
    run = subprocess.run([sys.executable, "-m", "rbsteer.cli", "verify", "--design", str(path)],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.startswith("rbsteer: error: design file") and "Traceback" not in run.stderr


def test_directory_as_design_and_unwritable_figure_folder(tmp_path, capsys):
    assert main(["verify", "--design", str(tmp_path)]) == 2
    assert "is not a file" in capsys.readouterr().err
    blocker = tmp_path / "f"
    blocker.write_text("x")
    assert main(["figures", "--out", str(blocker / "sub")]) == 2
    assert "cannot create figure folder" in capsys.readouterr().err

"""One controller interface: every kind answers for itself, and no shared module asks which kind it holds."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import codegen.kinds
import harness.kinds
import rbsteer.kinds
from design.errors import DesignError, RbsteerError
from design.kind import ControllerKind, KindRegistry
from design.library import ALL, NMPC, builtin
from design.loader import load_design
from harness.run import HarnessResult, ModeResult
from rbsteer.cli import main
from rbsteer.commands import harness as harness_command
from rbsteer.commands import simulate as simulate_command

ROOT = Path(__file__).resolve().parents[1]
#: Asking a design which kind it is: a string compared, a type tested, a kind's name in a shared module.
#: (a C item's ``kind`` in codegen.casadi_c is not a design's)
ASKS = re.compile(r'getattr\([^)]*"kind"|\b(d|design)\.kind\s*(==|!=|in\b)|"nmpc"'
                  r'|isinstance\([^)]*\b(Nmpc|Design|Ekf)\b')
#: A kind's own files: its value, its lowering and claims, and its part in each layer.
OWN = re.compile(r"(^|/)(nmpc[^/]*|closed_form[^/]*|estimator[^/]*|rti\.py|ekf\.py|spec\.py)$"
                 r"|/kinds/(closed_form|nmpc|estimator)(/|\.py$)")


def test_no_shared_module_asks_which_kind_it_holds():
    found = []
    for pkg in ("design", "codegen", "harness", "rbsteer"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if OWN.search(rel):
                continue
            for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if ASKS.search(line):
                    found.append(f"{rel}:{n}: {line.strip()}")
    assert not found, "\n".join(found)


def test_the_pattern_finds_the_asks_it_is_written_for():
    for line in ('if getattr(d, "kind", "") == "nmpc":', "if isinstance(d, (Design, Nmpc)):", 'd.kind == "nmpc"',
                 "isinstance(d, Ekf)"):
        assert ASKS.search(line), line
    assert not ASKS.search("part(design).lower(design, method)")


@pytest.mark.parametrize("name", list(ALL))
def test_every_builtin_is_a_kind_with_a_part_in_every_layer(name):
    d = builtin(name)
    assert isinstance(d, ControllerKind)
    for layer in (codegen.kinds.CODEGEN, harness.kinds.HARNESS, rbsteer.kinds.RUNS):
        assert layer.find(d) is not None, (name, layer.what)


LAYERS = ((codegen.kinds.CODEGEN, codegen.kinds.KindCodegen), (harness.kinds.HARNESS, harness.kinds.KindHarness),
          (rbsteer.kinds.RUNS, rbsteer.kinds.KindRuns))


@pytest.mark.parametrize("registry, protocol", LAYERS, ids=lambda v: getattr(v, "what", ""))
def test_every_part_answers_all_its_layer_asks(registry, protocol):
    asks = {n for n, v in vars(protocol).items() if callable(v) and not n.startswith("_")}
    asks |= set(getattr(protocol, "__annotations__", {}))
    assert asks, protocol
    for part in registry.parts():
        assert not [n for n in sorted(asks) if not hasattr(part, n)], type(part).__name__


class _Stranger:
    """A value that is no kind: it lacks every method of the interface."""

    name = "stranger"


def test_a_layer_without_a_part_refuses_in_one_line_naming_the_kind():
    reg = KindRegistry("code generator")
    with pytest.raises(DesignError, match=r"'stranger' is a _Stranger, which has no code generator"):
        reg.part(_Stranger())
    assert reg.find(_Stranger()) is None


def test_the_loader_takes_any_value_of_the_interface(tmp_path, capsys):
    """A third kind, written in a design file, loads; a layer that has no part for it says so, exit 2."""
    path = tmp_path / "third_kind.py"
    path.write_text('''
from design.kind import precision_refusal
from design.library import builtin


class Estimator:
    name, description, claims, precisions = "my-estimator", "a third kind", (), ("double",)
    plant, gains = builtin("smooth-steering").plant, ()

    def decide_claims(self):
        return []

    def precision_refusal(self, real):
        return precision_refusal(self, real)

    def symbolic_content(self):
        return []


design = Estimator()
''', encoding="utf-8")
    d = load_design(str(path))
    assert isinstance(d, ControllerKind) and d.name == "my-estimator"
    assert d.precision_refusal("float").startswith("my-estimator is validated in double only")
    assert main(["generate", "--design", str(path), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a Estimator, which has no code generator" in err


def test_harness_on_a_target_over_every_builtin_skips_by_name_what_does_not_fit(monkeypatch):
    ran = []

    def fake_run(design, target, method="rk4", real=None):
        ran.append(design.name)
        return HarnessResult(design.name, f"{real}, {target}", [ModeResult("api", 1, 0, "1 passed, 0 failed", 0)])

    monkeypatch.setattr(harness.kinds, "run_on_target", fake_run)
    lines = []
    report = harness_command.run(target="cortex-m0", emit=lines.append)
    assert report.code == 0
    assert set(report.values["skipped"]) == {*NMPC, "ekf-rigid-body"}
    assert all("runs on --target cortex-m4f only" in why for n, why in report.values["skipped"].items()
               if n.startswith("nmpc"))
    assert "no on-target harness" in report.values["skipped"]["ekf-rigid-body"]
    assert ran == [n for n in ALL if n not in report.values["skipped"]]
    assert lines[-1] == f"{len(ran)} passed, 0 failed"


def test_harness_on_a_target_refuses_a_named_design_that_does_not_fit(capsys):
    assert main(["harness", "--target", "cortex-m0", "--design", "nmpc-detumble"]) == 2
    assert "runs on --target cortex-m4f only" in capsys.readouterr().err


def test_an_nmpc_run_is_plotted_and_written_as_csv(tmp_path):
    from rbsteer.simulate import read_csv

    lines = []
    csv, png = tmp_path / "n.csv", tmp_path / "n.png"
    report = simulate_command.run("nmpc-detumble", t_final=2.0, plot=str(png), csv=str(csv), emit=lines.append)
    assert report.code == 0 and lines[0].startswith("nmpc-detumble, sampled every 0.2 s, t = 2 s")
    headers, data = read_csv(csv)
    assert headers == ["t [s]", "x1 [rad/s]", "x2 [rad/s]", "x3 [rad/s]", "tau1 [N m]", "tau2 [N m]"]
    run = report.values["result"].run
    assert data.shape == (len(run.t), 6)
    assert (data[:-1, 4:] == run.tau).all() and (abs(data[:-1, 4:]) <= 50).all()
    assert png.stat().st_size > 0


def test_harness_on_a_target_refuses_a_precision_its_kind_does_not_build_there(capsys):
    """--real on a target: each kind's own on-target precision, or a one-line refusal (no QEMU needed)."""
    assert main(["harness", "--target", "cortex-m4f", "--design", "smooth-steering", "--real", "double"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--target runs smooth-steering's float build only" in err
    assert main(["harness", "--target", "cortex-m4f", "--design", "nmpc-detumble", "--real", "float"]) == 2
    assert "nmpc-detumble is validated in double only" in capsys.readouterr().err
    assert main(["harness", "--target", "cortex-m0", "--real", "double"]) == 2  # every built-in skipped
    assert "no design runs on --target cortex-m0 as asked" in capsys.readouterr().err


def test_harness_on_a_target_runs_each_kind_in_its_own_precision_by_default(monkeypatch):
    """No --real: a closed-form law in float (the FPU's), nmpc-detumble-m4f in each precision it is validated in
    (double, then float: its whitened QP); --real picks one, and one the on-target harness does not build is
    refused in one line."""
    asked = []
    monkeypatch.setattr(harness.kinds, "run_on_target", lambda d, target, method="rk4", real=None:
                        asked.append((d.name, real)) or HarnessResult(d.name, f"{real}, {target}", []))
    report = harness_command.run(design=["smooth-steering", "nmpc-detumble-m4f"], target="cortex-m4f",
                                 emit=lambda line: None)
    assert report.code == 0 and asked == [("smooth-steering", "float"), ("nmpc-detumble-m4f", "double"),
                                          ("nmpc-detumble-m4f", "float")]
    report = harness_command.run(design=["nmpc-detumble-m4f"], real=["double"], target="cortex-m4f",
                                 emit=lambda line: None)
    assert asked[-1] == ("nmpc-detumble-m4f", "double") and len(asked) == 4
    with pytest.raises(RbsteerError, match=r"--target runs smooth-steering's float build only"):
        harness_command.run(design=["smooth-steering"], real=["double"], target="cortex-m4f", emit=lambda line: None)

"""Verdicts cached by content (design.cache): a hit when nothing changed, a miss when anything did."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import design.verify as verify_module
from design import cache
from design.loader import load_design
from rbsteer.cli import main

ROOT = Path(__file__).resolve().parents[1]
DAMPER = (ROOT / "tests" / "designs" / "rate_damper.py").read_text(encoding="utf-8")


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.delenv("RBSTEER_CACHE", raising=False)  # conftest turns the cache off for the other tests
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "verdicts"))
    return tmp_path / "verdicts"


@pytest.fixture
def decisions(monkeypatch):
    """How many times the design's claims were decided (not read from the cache)."""
    calls = []
    real = verify_module.design_claims
    monkeypatch.setattr(verify_module, "design_claims", lambda d: calls.append(d.name) or real(d))
    return calls


def _file(tmp_path, text, name="damper.py"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_nothing_changed_is_a_hit_with_the_same_verdicts(tmp_path, folder, decisions, capsys):
    path = _file(tmp_path, DAMPER)
    assert main(["verify", "--design", path, "--json"]) == 0
    first = capsys.readouterr().out
    assert main(["verify", "--design", path, "--json"]) == 0
    assert capsys.readouterr().out == first and decisions == ["rate-damper"]
    assert len(list(folder.glob("*.json"))) == 1


def test_one_coefficient_of_a_law_changed_is_a_miss(tmp_path, folder, decisions, capsys):
    assert main(["verify", "--design", _file(tmp_path, DAMPER), "--json"]) == 0
    changed = DAMPER.replace('- p["c"] * x1,', '- 2 * p["c"] * x1,')
    assert changed != DAMPER
    capsys.readouterr()
    main(["verify", "--design", _file(tmp_path, changed, "changed.py"), "--json"])
    vdot = {c["id"]: c["verdict"] for c in json.loads(capsys.readouterr().out)}["vdot"]
    assert decisions == ["rate-damper", "rate-damper"] and vdot == "fails"


def test_a_gain_default_or_a_claimed_vdot_changed_is_a_new_key(tmp_path):
    base = load_design(_file(tmp_path, DAMPER))
    for edit in (('Gain("c", 2.0', 'Gain("c", 2.5'), ('vdot="-c*x1**2 - c*x2**2"', 'vdot="-c*x1**2 - 2*c*x2**2"')):
        other = load_design(_file(tmp_path, DAMPER.replace(*edit), "other.py"))
        assert cache.key(other, "claims") != cache.key(base, "claims"), edit
    same = load_design(_file(tmp_path, DAMPER + "\n# a comment\n", "same.py"))
    assert cache.key(same, "claims") == cache.key(base, "claims")


def test_a_corrupt_entry_is_recomputed_never_trusted(tmp_path, folder, decisions, capsys):
    path = _file(tmp_path, DAMPER)
    assert main(["verify", "--design", path, "--json"]) == 0
    first = capsys.readouterr().out
    (entry,) = folder.glob("*.json")
    for junk in ("{not json", json.dumps({"key": "another", "claims": []}), ""):
        entry.write_text(junk, encoding="utf-8")
        assert main(["verify", "--design", path, "--json"]) == 0
        assert capsys.readouterr().out == first
    assert len(decisions) == 4 and json.loads(entry.read_text(encoding="utf-8"))["key"] == entry.stem


def test_no_cache_decides_afresh(tmp_path, folder, decisions, capsys):
    path = _file(tmp_path, DAMPER)
    for argv in (["verify", "--design", path], ["verify", "--design", path, "--no-cache"]):
        assert main(argv) == 0
    assert decisions == ["rate-damper", "rate-damper"]


def test_the_cache_lives_in_the_users_cache_folder(monkeypatch, tmp_path):
    monkeypatch.delenv("RBSTEER_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "rbsteer" / "verdicts"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache.cache_dir() == Path.home() / ".cache" / "rbsteer" / "verdicts"
    assert ROOT not in cache.cache_dir().parents


def test_the_environment_can_turn_it_off(tmp_path, folder, decisions, monkeypatch):
    monkeypatch.setenv("RBSTEER_CACHE", "off")
    path = _file(tmp_path, DAMPER)
    for _ in range(2):
        assert main(["verify", "--design", path]) == 0
    assert decisions == ["rate-damper", "rate-damper"] and not folder.exists()


def test_a_cache_that_cannot_be_written_costs_nothing_but_time(tmp_path, folder, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("", encoding="utf-8")
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(blocker / "verdicts"))  # a folder under a file
    assert main(["verify", "--design", _file(tmp_path, DAMPER)]) == 0
    assert capsys.readouterr().err == ""


def test_verify_of_built_ins_prints_its_kept_output_without_deciding(folder, decisions, capsys, monkeypatch):
    assert main(["verify", "--design", "smooth-steering", "--json"]) == 0
    first = capsys.readouterr().out
    kept = list((folder / "outputs").glob("*.json"))
    assert len(kept) == 1 and decisions == ["smooth-steering"]
    real = verify_module.verify
    monkeypatch.setattr(verify_module, "verify", lambda *a, **k: pytest.fail("decided again"))
    assert main(["verify", "--design", "smooth-steering", "--json"]) == 0
    assert capsys.readouterr().out == first
    kept[0].write_text("{not json", encoding="utf-8")  # corrupt: decided again, never trusted
    monkeypatch.setattr(verify_module, "verify", real)
    assert main(["verify", "--design", "smooth-steering", "--json"]) == 0
    assert capsys.readouterr().out == first and json.loads(kept[0].read_text(encoding="utf-8"))["code"] == 0


def test_a_design_files_output_is_not_kept(tmp_path, folder, capsys):
    assert main(["verify", "--design", _file(tmp_path, DAMPER)]) == 0
    assert not (folder / "outputs").exists()


def test_every_builtins_key_is_the_same_in_another_process():
    """A key is of content only: nmpc-reorient's held the address of a function inside a value (its settle
    groups' signal), so no other process found its verdicts."""
    import subprocess
    import sys

    from design.library import ALL

    code = ("from design.library import ALL; from design import cache; "
            "print(' '.join(cache.key(ALL[n](), 'claims') for n in ALL))")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert other.stdout.split() == [cache.key(ALL[n](), "claims") for n in ALL]

"""`rbsteer build`'s stages (rbsteer.pipeline): what each reports is what it made."""

import dataclasses
import shutil

import pytest

from design.library import builtin
from rbsteer.pipeline import SKIPPED, build

pytestmark = pytest.mark.c


@pytest.fixture
def stage_cache(tmp_path, monkeypatch):
    """The cache on (conftest turns it off), in a folder of this test's own."""
    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _build(out, designs):
    lines = []
    assert build(out, designs=designs, emit=lines.append) == 0, lines
    return {line.split(":")[0].strip(): line for line in lines[1:-1]}  # stage -> its line (one design)


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_a_second_build_skips_what_did_not_change_and_reruns_what_did(tmp_path, stage_cache):
    out, smooth = tmp_path / "gen", builtin("smooth-steering")
    first = _build(out, [smooth])
    assert not any(SKIPPED in line for line in first.values()), first
    again = _build(out, [smooth])
    assert all(SKIPPED in again[stage] for stage in ("verify", "generate", "compile", "harness")), again
    gains = tuple(dataclasses.replace(g, default=g.default * 1.5) if i == 0 else g for i, g in enumerate(smooth.gains))
    changed = _build(out, [dataclasses.replace(smooth, gains=gains)])  # one input of the design
    assert not any(SKIPPED in line for line in changed.values()), changed
    edited = out / "rbs_smooth_steering.c"
    edited.write_text(edited.read_text(encoding="utf-8") + "/* edited by hand */\n", encoding="utf-8")
    assert SKIPPED not in _build(out, [dataclasses.replace(smooth, gains=gains)])["generate"]  # outputs checked
    for record in (stage_cache / "stages").glob("*.json"):
        record.write_text("{corrupt", encoding="utf-8")
    assert not any(SKIPPED in line for line in _build(out, [smooth]).values() if "verify" not in line)

"""`rbsteer build`'s stages (rbsteer.pipeline): what each reports is what it made."""

import shutil
from pathlib import Path

import pytest

from design.library import ALL
from harness.build import find_compiler
from rbsteer.pipeline import _compile_folder

pytestmark = pytest.mark.c
COMMITTED = Path(__file__).resolve().parents[1] / "generated_c"


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_compile_stage_counts_the_libraries_the_makefile_wrote(tmp_path):
    out = tmp_path / "generated_c"
    shutil.copytree(COMMITTED, out)
    ok, note = _compile_folder(out, find_compiler())
    assert ok, note
    assert note.startswith(f"{len(ALL)} static libraries, 0 warnings"), note  # the double build: every design
    assert not (out / "build").exists()  # the scratch build folder is removed

"""cppcheck's MISRA C:2012 addon on the templated API files: every finding is a recorded deviation."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from codegen.lowering import lower
from design.library import BUILTIN, builtin

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "generated_c"
DOC = ROOT / "docs" / "misra.md"

pytestmark = pytest.mark.skipif(shutil.which("cppcheck") is None,
                                reason="cppcheck is not installed (Debian: cppcheck): the MISRA review cannot run")


def _deviations() -> dict:
    """rule -> {design: count}, from the table in docs/misra.md (its header row names the designs)."""
    lines = [line for line in DOC.read_text().splitlines() if line.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[0] == "rule" and header[-1].startswith("deviation"), header
    names = header[1:-1]
    out = {}
    for line in lines[1:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if re.fullmatch(r"\d+\.\d+", cells[0]):
            out[cells[0]] = dict(zip(names, map(int, cells[1:-1])))
    return out


def test_the_table_covers_every_built_in_design():
    assert all(set(counts) == set(BUILTIN) for counts in _deviations().values())


@pytest.mark.parametrize("real", ["float", "double"])
@pytest.mark.parametrize("name", list(BUILTIN))
def test_every_misra_finding_is_a_recorded_deviation(tmp_path, name, real):
    src = COMMITTED / f"{lower(builtin(name)).prefix}.c"
    run = subprocess.run(["cppcheck", "--addon=misra", "--std=c99", f"-I{COMMITTED}", f"-DRBSTEER_REAL={real}",
                          "--suppress=missingIncludeSystem", f"--cppcheck-build-dir={tmp_path}", str(src)],
                         capture_output=True, text=True, cwd=tmp_path)
    if "misra" not in run.stderr and "Bailing out" in run.stderr:
        pytest.skip(f"cppcheck's misra addon did not run: {run.stderr.strip()[:200]}")
    found = {}
    for rule in re.findall(r"misra-c2012-(\d+\.\d+)", run.stderr):
        found[rule] = found.get(rule, 0) + 1
    recorded = {rule: counts[name] for rule, counts in _deviations().items() if counts.get(name)}
    assert found == recorded, f"{src.name} ({real}): found {found}, docs/misra.md records {recorded}"

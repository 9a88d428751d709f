"""On-target runs: the float build on QEMU's Cortex-M4F and Cortex-M0 boards against Python and the host."""

import shutil
import subprocess

import pytest

from design.library import builtin
from harness.target import TARGETS, image_report, missing_tools, run_target_harness
from rbsteer.cli import main

pytestmark = [pytest.mark.c, pytest.mark.skipif(
    bool(missing_tools()), reason=f"on-target runs need {', '.join(missing_tools())} (Debian: gcc-arm-none-eabi, "
                                  "libnewlib-arm-none-eabi, qemu-system-arm)")]


@pytest.mark.parametrize("target", list(TARGETS))
def test_float_build_on_target_matches_python_and_the_host_bit_for_bit(target):
    res = run_target_harness(builtin("paper-adaptive"), target, n_random=10, steps=300)
    assert res.ok, "\n".join(m.output for m in res.modes)
    modes = {m.mode: m for m in res.modes}
    assert set(modes) == {"vectors", "host-identical", "closed-loop", "api", "image"}
    assert modes["vectors"].passed > 100 and modes["host-identical"].failed == 0
    assert "bit-identical to the host float build" in modes["host-identical"].output
    assert ".text " in modes["image"].output and "undefined symbols:" in modes["image"].output
    if TARGETS[target].single_fpu:
        assert "undefined symbols: none" in modes["image"].output


def test_harness_command_on_target_ends_with_the_count(capsys):
    assert main(["harness", "--target", "cortex-m0", "--design", "smooth-steering"]) == 0
    out = capsys.readouterr().out
    assert "== smooth-steering (float, cortex-m0) ==" in out
    last = out.strip().splitlines()[-1]
    assert last.endswith(" passed, 0 failed") and int(last.split()[0]) > 100


def test_image_check_fails_on_double_arithmetic(tmp_path):
    src = tmp_path / "d.c"
    src.write_text("double twice(double a);\ndouble twice(double a) { return a * 2.5; }\n")
    obj = tmp_path / "d.o"
    target = TARGETS["cortex-m4f"]
    subprocess.run([shutil.which("arm-none-eabi-gcc"), *target.flags, "-O2", "-c", str(src), "-o", str(obj)],
                   check=True)
    rep = image_report([obj], target)
    assert rep.failed == 1 and "__aeabi_dmul" in rep.output

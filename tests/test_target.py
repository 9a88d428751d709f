"""On-target runs: every built-in on QEMU's Cortex-M4F and Cortex-M0 boards, against Python and the host."""

import shutil
import subprocess

import pytest

from codegen.libm import library_calls
from codegen.lowering import lower
from design.library import ALL, NMPC, builtin
from harness.kinds import refusal
from harness.nmpc_target import run_nmpc_target
from harness.target import TARGETS, image_report, missing_tools, run_target_harness
from rbsteer.cli import main

pytestmark = [pytest.mark.c, pytest.mark.skipif(
    bool(missing_tools()), reason=f"on-target runs need {', '.join(missing_tools())} (Debian: gcc-arm-none-eabi, "
                                  "libnewlib-arm-none-eabi, qemu-system-arm)")]


def _on_target_runs():
    """(design, target, precision): every built-in on every target it claims, in each precision its on-target
    harness builds: a closed-form law on every target, in float; an NMPC design on the target it is sized for
    (`Nmpc.target`: nmpc-detumble-m4f on the Cortex-M4F; the host designs run there by `rbsteer harness --target`,
    their image reported, not held to the board's budget), in its `precisions`."""
    for name in ALL:
        reals = NMPC[name]().precisions if name in NMPC else ("float",)
        for target in TARGETS:
            if name in NMPC and NMPC[name]().target != target:
                continue
            for real in reals:
                yield name, target, real


@pytest.mark.parametrize("name, target, real", list(_on_target_runs()))
def test_every_builtin_on_every_target_matches_python_and_the_host(name, target, real):
    d = builtin(name)
    why = refusal(d, target=target)  # the kind's own reason (an NMPC step does not fit the micro:bit)
    if why:
        pytest.skip(why)
    if name in NMPC:
        res = run_nmpc_target(d, target, real=real)
        assert res.real == f"{real}, {target}"
        assert res.ok, "\n".join(m.output for m in res.modes)
        assert [m.mode for m in res.modes] == ["vectors", "closed-loop", "api", "image", "count"]
        count = res.modes[-1].output  # instructions per step, counted under QEMU's -icount
        assert f"mode count ({real}): instructions per step" in count and "40 instructions a tick" in count
        if target == "cortex-m4f":  # the board's flash and RAM, the limits the image is checked against
            image = res.modes[-2].output
            assert "limit 65536 B" in image and "limit 262144 B" in image
            # a float image on the FPU calls no software double, and is measured against issue 19's budget
            assert ("issue 19's float budget" in image) == (real == "float") and "FAIL" not in image
        return
    res = run_target_harness(d, target, n_random=10, steps=300)
    assert res.real == f"{real}, {target}"
    assert res.ok, "\n".join(m.output for m in res.modes)
    modes = {m.mode: m for m in res.modes}
    assert set(modes) == {"vectors", "host-identical", "closed-loop", "api", "image"}
    assert modes["vectors"].passed > 100 and modes["host-identical"].failed == 0
    assert "bit-identical to the host float build" in modes["host-identical"].output
    calls = set().union(*(library_calls(f) for f in lower(d).functions))
    # bit for bit unless a freely rounding library function is called (fast-steering's powf)
    assert ("records through" in modes["host-identical"].output) == bool(calls)
    assert ".text " in modes["image"].output and "undefined symbols:" in modes["image"].output
    if TARGETS[target].single_fpu and not calls:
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

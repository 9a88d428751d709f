"""An NMPC design's C cross-compiled for a Cortex-M and run on QEMU (semihosting): vectors, closed loop, image.

The same nmpc_harness.c and the same files as the host harness (harness/nmpc.py), in
each precision the design is validated in (`design.nmpc.Nmpc.precisions`): double (a
Cortex-M4F computes it in software) and, for nmpc-detumble-m4f's whitened QP, float on
the FPU (hard-float ABI). Modes: **vectors**, **closed-loop** and **api** on the target
against CasADi's virtual machine (double: the host's double tolerances, the target's IEEE
double being bit-identical with -ffp-contract=off; float: the host's float rules, the
agreement reported and the contract asserted), and **image**: ``.text``/``.data``/``.bss``
of the design's two objects, the linked image's size, and the worst stack of ``step``;
RAM is the state struct, the image's data and bss, and that stack. A float image must
call no double-precision routine (the FPU is single precision), and is measured against
issue 19's float budget too (64 KB of code, 16 KB of RAM: reported).
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from codegen.generate import generate
from codegen.lowering import c_prefix
from design.rti import lower_nmpc

from .build import HarnessBuildError, harness_units, write_plant_c
from .nmpc import TOLERANCES, _closed_loop_file, harness_defines, nmpc_vectors
from .run import HarnessResult, ModeResult
from .stack import stack_usage
from .target import CC, TARGETS, _cc, _folder, _qemu, _target_flags, double_calls, missing_tools

__all__ = ["run_nmpc_target", "target_refusal", "RAM_LIMIT", "CODE_LIMIT", "FITS"]

#: The issue's budget for the M4F configuration (bytes).
CODE_LIMIT, RAM_LIMIT = 256 * 1024, 64 * 1024
#: Issue 19's budget for the float build on the M4F (bytes): reported, not asserted.
FLOAT_CODE_LIMIT, FLOAT_RAM_LIMIT = 64 * 1024, 16 * 1024
#: The count mode's clock: QEMU's -icount with one instruction per ns of virtual time, unaligned to the host's.
ICOUNT = ("-icount", "shift=0,align=off")
#: The M4F's clock for the time the counts mean, and the cycles per instruction assumed (a lower bound: the
#: FPU's divide and square root take 14 cycles, loads and branches more than one).
CLOCK_HZ, CPI = 168e6, 1.0
#: The targets an NMPC design fits: its step's work arrays need more RAM than the micro:bit's 16 KB.
FITS = ("cortex-m4f",)


def _flags(c_dir: Path, obj_dir: Path, target, real: str = "double") -> list:
    flags = _target_flags(c_dir, obj_dir, target)
    return [a if a != "-DRBSTEER_REAL=float" else f"-DRBSTEER_REAL={real}" for a in flags]


def _image(elf: Path, objects, state_bytes: int, stack: int, target, sized: bool = True,
           real: str = "double") -> ModeResult:
    """The image mode's figures; the budget is asserted where the design is sized for the target (its
    ``target``), reported otherwise (nmpc-reorient is a host design: it runs on the board, it is not sized
    for its flash and RAM)."""
    def sizes(paths):
        out = subprocess.run([target.tool("size"), *map(str, paths)], capture_output=True, text=True, check=True)
        rows = [line.split() for line in out.stdout.splitlines()[1:]]
        return [sum(int(r[i]) for r in rows) for i in range(3)]

    text, data, bss = sizes(objects)
    etext, edata, ebss = sizes([elf])
    ram = state_bytes + data + bss + stack
    code = text + data
    fits = code <= CODE_LIMIT and ram <= RAM_LIMIT
    ok = fits or not sized
    lib = "the C library and soft double" if real == "double" else "the C library"
    lines = [f"mode image ({real}): design objects .text {text} B, .data {data} B, .bss {bss} B; linked harness "
             f"image .text {etext} B (with {lib})",
             f"  RAM: state {state_bytes} B + data/bss {data + bss} B + step's stack {stack} B = {ram} B "
             f"(limit {RAM_LIMIT} B); code {code} B (limit {CODE_LIMIT} B)"]
    if not fits:
        lines.append("FAIL over the Cortex-M4F budget" if sized else
                     "over the Cortex-M4F budget: not asserted, the design is not sized for this target")
    if real == "float":
        doubles = double_calls(objects, target)
        if doubles and target.single_fpu:
            ok = False
            lines.append(f"FAIL double-precision arithmetic on a single-precision FPU: {', '.join(doubles)}")
        lines.append(f"  issue 19's float budget (reported): code {code} B of {FLOAT_CODE_LIMIT} B "
                     f"({'within' if code <= FLOAT_CODE_LIMIT else 'over'}), RAM {ram} B of {FLOAT_RAM_LIMIT} B "
                     f"({'within' if ram <= FLOAT_RAM_LIMIT else 'over'})")
    lines.append(f"{int(ok)} passed, {int(not ok)} failed")
    return ModeResult("image", int(ok), int(not ok), "\n".join(lines), 0)


def _count(target, elf: Path, loop: Path, real: str, dt: float) -> ModeResult:
    """Instructions per ``step`` on the target, counted by its SysTick under QEMU's -icount (nmpc_harness.c's
    count mode, the closed loop of ``loop``) and calibrated against a loop of known length."""
    run = _qemu(target, elf, "count", str(loop), qemu_args=ICOUNT)
    cal = re.search(r"^(\d+) ticks for (\d+) instructions$", run.output, re.M)
    ticks = [int(m.group(1)) for m in re.finditer(r"^I \d+ (\d+)$", run.output, re.M)]
    if run.returncode != 0 or cal is None or len(ticks) < 2 or int(cal.group(1)) == 0:
        return ModeResult("count", 0, 1, f"mode count ({real}): FAIL no counts\n{run.output[-400:]}", 1)
    per_tick = int(cal.group(2)) / int(cal.group(1))
    insns = np.array(ticks, float) * per_tick
    first, rest = insns[0], insns[1:]
    med, worst = float(np.median(rest)), float(rest.max())

    def at_clock(n):
        return n * CPI / CLOCK_HZ

    lines = [f"mode count ({real}): instructions per step (QEMU -icount, the SysTick calibrated at {per_tick:.4g} "
             f"instructions a tick): the first (cold) sample {first:,.0f}; after it median {med:,.0f}, worst "
             f"{worst:,.0f} over {len(rest)} samples",
             f"  at {CLOCK_HZ / 1e6:g} MHz and {CPI:g} cycle per instruction: median {at_clock(med) * 1e3:.3f} ms, "
             f"worst {at_clock(worst) * 1e3:.3f} ms, cold {at_clock(first) * 1e3:.2f} ms, against the "
             f"{dt * 1e3:g} ms sample", "1 passed, 0 failed"]
    return ModeResult("count", 1, 0, "\n".join(lines), 0)


def target_refusal(design, target: str) -> str | None:
    """None when an NMPC design fits ``target``, else why not: only the Cortex-M4F board has the RAM."""
    if target in FITS:
        return None
    return (f"design {design.name} runs on --target cortex-m4f only: its step keeps tens of KB of work arrays on "
            "the stack (29 KB for nmpc-detumble-m4f in double, 15 KB in float), more than the micro:bit's 16 KB "
            "of RAM leaves")


def run_nmpc_target(design, target: str = "cortex-m4f", work: str | Path | None = None,
                    samples: int | None = None, real: str = "double") -> HarnessResult:
    """Cross-compile the design and harness/nmpc_harness.c for ``target`` in ``real``, run them on QEMU (see the
    module doc)."""
    why = target_refusal(design, target) or design.precision_refusal(real)
    if why:
        raise HarnessBuildError(why)
    missing = missing_tools()
    if missing:
        raise HarnessBuildError(f"--target {target} needs {', '.join(missing)} on PATH (Debian: gcc-arm-none-eabi, "
                                "libnewlib-arm-none-eabi, qemu-system-arm)")
    tgt = TARGETS[target]
    samples = samples or int(round(design.t_final / design.sample))
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        low = lower_nmpc(design, c_prefix(design))
        c_dir, obj = base / "c", base / f"obj-{target}-{real}"
        generate([design], c_dir)
        obj.mkdir(parents=True, exist_ok=True)
        npp = write_plant_c(design.plant, obj)
        src = Path(str(resources.files("harness").joinpath("nmpc_harness.c")))
        common = [*_flags(c_dir, obj, tgt, real), f"-I{src.parent}"]
        prefix = low.prefix
        units = harness_units(low, c_dir, obj, src, npp, ("-DNMPC_HARNESS_NO_CLOCK", "-DNMPC_HARNESS_COUNT",
                                                           *harness_defines(low)))
        objects = []
        for path, extra in units:
            o = obj / (path.stem + ".o")
            _cc([*common, *extra, "-c", str(path), "-o", str(o)], path.name)
            objects.append(o)
        arch = [*tgt.flags, "-ffp-contract=off"]
        startup = obj / "startup.o"
        _cc(["-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror", *arch, "-c", str(_folder() / "startup.c"), "-o",
             str(startup)], "startup.c")
        elf = obj / "nmpc_harness.elf"
        _cc([*arch, "--specs=nano.specs", "--specs=rdimon.specs", "-u", "_printf_float", "-nostartfiles",
             f"-L{_folder()}", "-T", str(_folder() / tgt.linker_script), *map(str, objects), str(startup), "-lm",
             "-lrdimon", "-o", str(elf)], "the harness image")
        vec = base / f"vectors-{real}.txt"
        tol = TOLERANCES[real]["vectors"]
        vec.write_text(f"tol {tol[0]!r} {tol[1]!r}\n" + "\n".join(nmpc_vectors(low)) + "\n", encoding="utf-8")
        loop = base / f"closed-loop-{real}.txt"
        _closed_loop_file(low, loop, real, samples)
        step_name = f"{prefix}_step_{real}"
        (usage,) = stack_usage(CC, _flags(c_dir, base / f"stack-{real}", tgt, real), [c_dir / f"{prefix}.c",
                                                                                c_dir / f"{prefix}_casadi.c"],
                               base / f"stack-{real}", [step_name])
        size = 8 if real == "double" else 4
        state_bytes = size * 2 * low.nw + 8  # two plans and the warm flag (padded)
        modes = [_qemu(tgt, elf, "vectors", str(vec)), _qemu(tgt, elf, "closed-loop", str(loop)),
                 _qemu(tgt, elf, "api"), _image(elf, objects[:2], state_bytes, usage.bytes, tgt,
                                                     sized=design.target == target, real=real),
                 _count(tgt, elf, loop, real, design.sample)]
        return HarnessResult(design.name, f"{real}, {target}", modes)

"""An NMPC design's C cross-compiled for a Cortex-M and run on QEMU (semihosting): vectors, closed loop, image.

The same nmpc_harness.c and the same files as the host harness (harness/nmpc.py), in
double precision (the built-in NMPC designs refuse float, nmpc-detumble-m4f's whitened QP
included until its float build is validated here; a Cortex-M4F computes double in
software). Modes: **vectors**, **closed-loop** and **api** on the target against
CasADi's virtual machine (the host's double tolerances: the target's IEEE double is
bit-identical with -ffp-contract=off), and **image**: ``.text``/``.data``/``.bss`` of the
design's two objects, the linked image's size, and the worst stack of ``step``; RAM is
the state struct, the image's data and bss, and that stack.
"""

from __future__ import annotations

import subprocess
import tempfile
from importlib import resources
from pathlib import Path

from codegen.generate import generate
from codegen.lowering import c_prefix
from design.rti import lower_nmpc

from .build import HarnessBuildError, harness_units, write_plant_c
from .nmpc import TOLERANCES, _closed_loop_file, harness_defines, nmpc_vectors
from .run import HarnessResult, ModeResult
from .stack import stack_usage
from .target import CC, TARGETS, _cc, _folder, _qemu, _target_flags, missing_tools

__all__ = ["run_nmpc_target", "target_refusal", "RAM_LIMIT", "CODE_LIMIT", "FITS"]

#: The issue's budget for the M4F configuration (bytes).
CODE_LIMIT, RAM_LIMIT = 256 * 1024, 64 * 1024
#: The targets an NMPC design fits: its step's work arrays need more RAM than the micro:bit's 16 KB.
FITS = ("cortex-m4f",)


def _flags(c_dir: Path, obj_dir: Path, target) -> list:
    flags = _target_flags(c_dir, obj_dir, target)
    return [a if a != "-DRBSTEER_REAL=float" else "-DRBSTEER_REAL=double" for a in flags]


def _image(elf: Path, objects, state_bytes: int, stack: int, target, sized: bool = True) -> ModeResult:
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
    lines = [f"mode image: design objects .text {text} B, .data {data} B, .bss {bss} B; linked harness image "
             f".text {etext} B (with the C library and soft double)",
             f"  RAM: state {state_bytes} B + data/bss {data + bss} B + step's stack {stack} B = {ram} B "
             f"(limit {RAM_LIMIT} B); code {code} B (limit {CODE_LIMIT} B)"]
    if not fits:
        lines.append("FAIL over the Cortex-M4F budget" if sized else
                     "over the Cortex-M4F budget: not asserted, the design is not sized for this target")
    lines.append(f"{int(ok)} passed, {int(not ok)} failed")
    return ModeResult("image", int(ok), int(not ok), "\n".join(lines), 0)


def target_refusal(design, target: str) -> str | None:
    """None when an NMPC design fits ``target``, else why not: only the Cortex-M4F board has the RAM."""
    if target in FITS:
        return None
    return (f"design {design.name} runs on --target cortex-m4f only: its step keeps tens of KB of work arrays on "
            "the stack (25 KB for nmpc-detumble-m4f), more than the micro:bit's 16 KB of RAM")


def run_nmpc_target(design, target: str = "cortex-m4f", work: str | Path | None = None,
                    samples: int | None = None) -> HarnessResult:
    """Cross-compile the design and harness/nmpc_harness.c for ``target``, run them on QEMU (see the module doc)."""
    why = target_refusal(design, target)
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
        c_dir, obj = base / "c", base / f"obj-{target}"
        generate([design], c_dir)
        obj.mkdir(parents=True, exist_ok=True)
        npp = write_plant_c(design.plant, obj)
        src = Path(str(resources.files("harness").joinpath("nmpc_harness.c")))
        common = [*_flags(c_dir, obj, tgt), f"-I{src.parent}"]
        prefix = low.prefix
        units = harness_units(low, c_dir, obj, src, npp, ("-DNMPC_HARNESS_NO_CLOCK", *harness_defines(low)))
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
        vec = base / "vectors.txt"
        tol = TOLERANCES["double"]["vectors"]
        vec.write_text(f"tol {tol[0]!r} {tol[1]!r}\n" + "\n".join(nmpc_vectors(low)) + "\n", encoding="utf-8")
        loop = base / "closed-loop.txt"
        _closed_loop_file(low, loop, "double", samples)
        step_name = f"{prefix}_step_double"
        (usage,) = stack_usage(CC, _flags(c_dir, base / "stack", tgt), [c_dir / f"{prefix}.c",
                                                                          c_dir / f"{prefix}_casadi.c"],
                               base / "stack", [step_name])
        state_bytes = 8 * 2 * low.nw + 8  # two plans of doubles and the warm flag (padded)
        modes = [_qemu(tgt, elf, "vectors", str(vec)), _qemu(tgt, elf, "closed-loop", str(loop)),
                 _qemu(tgt, elf, "api"), _image(elf, objects[:2], state_bytes, usage.bytes, tgt,
                                                     sized=design.target == target)]
        return HarnessResult(design.name, f"double, {target}", modes)

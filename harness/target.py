"""`rbsteer harness --target`: the float build cross-compiled for a Cortex-M and run on QEMU with semihosting.

The target runs the same harness.c on the same vectors as the host (fewer of them),
reading its files from the host by semihosting. Four checks per design:

- **vectors** on the target, against Python (the float tolerances, every return code);
- **host-identical**: each record's outputs against the host float build (both built
  with ``-ffp-contract=off``): bit for bit where the record's function calls no C library
  maths function that may round freely (`codegen.libm`: ``powf``, ``tanhf``, ...; the
  target's newlib is not the host's glibc), and within `LIBM_ULPS` ulps of each output's
  rounding-error scale s (`harness.scale`; an ulp of s taken as FLT_EPSILON x s) where it calls one;
- **closed-loop** and **api** on the target;
- **image**: ``.text``/``.data``/``.bss`` of the design's objects and their undefined
  symbols; for a target with a single-precision FPU, none may be double arithmetic
  (``__aeabi_d*``, ``__aeabi_f2d``, double libm).

The folder ``harness/targets/cortex_m/`` holds the start code and the linker scripts.
"""

from __future__ import annotations

import math
import re
import shutil
import struct
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

from codegen.generate import generate
from codegen.kinds.closed_form.context import API_FUNCTIONS
from codegen.libm import library_calls
from codegen.lowering import lower
from codegen.targets import CROSS, Target
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS

from .build import HarnessBuildError, compile_harness, write_plant_c
from .closed_loop import ClosedLoopSetup, simulate, write_closed_loop
from .run import CLOSED_LOOP_TOL, HarnessResult, ModeResult, _run_mode
from .stack import stack_usage
from .vectors import EPS, build_vectors, write_vectors

__all__ = ["Target", "TARGETS", "TOOLS", "LIBM_ULPS", "missing_tools", "run_target_harness", "image_report",
           "external_symbols", "double_calls"]

#: The targets the harness runs on QEMU: the cross targets of the one table (codegen.targets).
TARGETS = {t.name: t for t in CROSS}
TOOLS = tuple(dict.fromkeys(tool for t in CROSS for tool in (t.cc, t.tool("nm"), t.tool("size"), t.qemu)))
CC = CROSS[0].cc
#: Symbols that mean double-precision arithmetic on a Cortex-M.
DOUBLE_SYMBOLS = re.compile(r"^(__aeabi_d\w+|__aeabi_f2d|__aeabi_l2d|__aeabi_ul2d|__aeabi_i2d|__aeabi_ui2d|"
                            r"sqrt|pow|exp|log|sin|cos|tan|atan2?|fabs|floor|ceil|fmod|hypot|tanh)$")
_TIMEOUT = 300
#: How far the target may differ from the host in a record whose function calls a freely rounding library
#: function, in ulps of each output's rounding-error scale s (an ulp of s taken as FLT_EPSILON x s): each
#: library is within about 1 ulp of the true result, and the law carries that difference on no further than
#: its own rounding, which s bounds (measured worst: 0.15, fast-steering's powf on the M4F; docs/harness.md).
LIBM_ULPS = 4


def missing_tools() -> list:
    """The cross tools and QEMU that are not on PATH (Debian: gcc-arm-none-eabi, libnewlib-arm-none-eabi,
    qemu-system-arm)."""
    return [t for t in TOOLS if shutil.which(t) is None]


def _folder() -> Path:
    return Path(str(resources.files("harness").joinpath("targets", "cortex_m")))


def _cc(args, what):
    run = subprocess.run([CC, *args], capture_output=True, text=True, check=False)
    if run.returncode != 0 or run.stderr.strip():
        msg = (run.stderr or run.stdout).strip().splitlines()
        raise HarnessBuildError(f"cross-compiling {what} failed: " + " | ".join(msg[:6]))


def _target_flags(c_dir: Path, obj_dir: Path, target: Target) -> list:
    return [*STD_FLAGS, *WARN_FLAGS, "-Werror", "-O2", *target.flags, "-ffp-contract=off", "-DRBSTEER_REAL=float",
            f"-I{c_dir}", f"-I{obj_dir}"]


def _compile_target(low, c_dir: Path, obj_dir: Path, target: Target) -> tuple[Path, list]:
    """The harness image for ``target``, and the design's two objects (for the image report)."""
    obj_dir.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(low.design.plant, obj_dir)
    prefix = low.prefix
    arch = [*target.flags, "-ffp-contract=off"]
    common = _target_flags(c_dir, obj_dir, target)
    design_units = [c_dir / f"{prefix}.c", c_dir / f"{prefix}_casadi.c"]
    harness_c = Path(str(resources.files("harness").joinpath("harness.c")))
    units = [(u, list(STRICT_FLAGS)) for u in design_units] + [
        (obj_dir / "rbsteer_plant_rk4.c", []),
        (harness_c, [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"',
                     f"-DRBS_NPP={npp}"]),
    ]
    objects = []
    for src, extra in units:
        obj = obj_dir / (src.stem + ".o")
        _cc([*common, *extra, "-c", str(src), "-o", str(obj)], src.name)
        objects.append(obj)
    # the start code is GNU C (inline assembly, a stack address in the vector table)
    startup = obj_dir / "startup.o"
    _cc(["-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror", *arch, "-c", str(_folder() / "startup.c"), "-o",
         str(startup)], "startup.c")
    objects.append(startup)
    elf = obj_dir / "harness.elf"
    _cc([*arch, "--specs=nano.specs", "--specs=rdimon.specs", "-u", "_printf_float", "-nostartfiles",
         f"-L{_folder()}", "-T", str(_folder() / target.linker_script), *map(str, objects), "-lm", "-lrdimon",
         "-o", str(elf)], "the harness image")
    return elf, objects[:2]


def _qemu(target: Target, elf: Path, *args, qemu_args=()) -> ModeResult:
    """The harness ``elf`` run on ``target``'s board with ``args`` (``qemu_args``: QEMU's own, e.g. -icount)."""
    cmd = [target.qemu, "-M", target.machine, "-nographic", "-monitor", "none", "-serial", "none", *qemu_args,
           "-semihosting-config", "enable=on,target=native," + ",".join(f"arg={a}" for a in ("harness", *args)),
           "-kernel", str(elf)]
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=_TIMEOUT)
    except subprocess.TimeoutExpired:
        return ModeResult(args[0], 0, 1, f"{target.name}: QEMU did not finish in {_TIMEOUT} s", 1)
    m = re.search(r"^(\d+) passed, (\d+) failed$", run.stdout, re.M)
    passed, failed = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    return ModeResult(args[0], passed, failed, (run.stdout + run.stderr).strip(), run.returncode)


def _dumps(text: str) -> dict:
    return {line.split()[1]: line for line in text.splitlines() if line.startswith("= ")}


def _values(line: str) -> tuple:
    """A dump line's return code and outputs: (rc, [(value, bits as an int), ...])."""
    _, _, rc, *words = line.split()
    fmt = {8: ">f", 16: ">d"}
    return rc, [(struct.unpack(fmt[len(w)], bytes.fromhex(w))[0], int(w, 16)) for w in words]


def _ulps(va: float, vb: float, ia: int, ib: int) -> float:
    return abs(ia - ib) if (va < 0) == (vb < 0) else float("inf")  # the same sign: bit patterns are ordered


def _libm_diff(ha: str, hb: str, scales, real: str):
    """(ulps of the value, ulps of the error scale) of the worst output, or None if they cannot be compared."""
    (rca, xa), (rcb, xb) = _values(ha), _values(hb)
    if rca != rcb or len(xa) != len(xb) or len(xa) > len(scales):
        return None
    worst = (0.0, 0.0)
    for (va, ia), (vb, ib), s in zip(xa, xb, scales):
        if ia == ib:
            continue
        if not (math.isfinite(va) and math.isfinite(vb) and s > 0):
            return None
        worst = max(worst[0], _ulps(va, vb, ia, ib)), max(worst[1], abs(va - vb) / (EPS[real] * s))
    return worst


def _identical(host: ModeResult, tgt: ModeResult, target: Target, low, records, real: str = "float") -> ModeResult:
    """Each dumped record of the target against the host's: bit for bit, or within `LIBM_ULPS` where its
    function calls a freely rounding library function (`codegen.libm`)."""
    a, b = _dumps(host.output), _dumps(tgt.output)
    calls = {kind: library_calls(fn) for kind, fn in zip("CUS", low.functions)}
    same, near, differ, worst = 0, 0, [], (0.0, 0.0)
    for k, line in a.items():
        other = b.get(k)
        if other == line:
            same += 1
            continue
        rec = records[int(k) - 1]  # harness.c numbers every record of the file from 1
        diff = _libm_diff(line, other, rec.scales, real) if other and calls[rec.kind] else None
        if diff is not None and diff[1] <= LIBM_ULPS:
            near += 1
            worst = max(worst[0], diff[0]), max(worst[1], diff[1])
        else:
            differ.append(k)
    names = sorted({f"{n}f" if real == "float" else n for c in calls.values() for n in c})
    lines = [f"mode host-identical, {target.name}: {same} of {len(a)} records bit-identical to the host {real} "
             f"build (-ffp-contract=off on both)"]
    if names:
        lines.append(f"  records through {', '.join(names)} (the C library's, rounded freely: codegen.libm) may "
                     f"differ by {LIBM_ULPS} ulp of their error scale s ({LIBM_ULPS} FLT_EPSILON x s): {near} did, "
                     f"worst {worst[0]:.0f} ulp of the value, {worst[1]:.2g} FLT_EPSILON x s")
    lines += [f"FAIL record {k}: host {a[k][2:]} | target {b.get(k, 'missing')[2:]}" for k in differ[:5]]
    failed = len(differ) + (0 if a else 1)
    lines.append(f"{same + near} passed, {failed} failed")
    return ModeResult("host-identical", same + near, failed, "\n".join(lines), 0)


def external_symbols(objects, target: Target) -> list:
    """The symbols the objects use and none of them defines (the C library, the compiler's runtime), sorted."""
    nm = subprocess.run([target.tool("nm"), "-u", *map(str, objects)], capture_output=True, text=True, check=True)
    undefined = sorted({ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip().startswith("U")})
    own = {ln.split()[-1] for ln in subprocess.run([target.tool("nm"), "--defined-only", *map(str, objects)],
                                                    capture_output=True, text=True, check=True).stdout.splitlines()
           if len(ln.split()) == 3}
    return [u for u in undefined if u not in own]


def double_calls(objects, target: Target) -> list:
    """The software double-precision routines among the objects' `external_symbols` (`DOUBLE_SYMBOLS`)."""
    return [u for u in external_symbols(objects, target) if DOUBLE_SYMBOLS.match(u)]


def image_report(objects, target: Target, stack=()) -> ModeResult:
    """Sizes, stack and undefined symbols of the design's objects; double arithmetic fails a single-FPU target."""
    size = subprocess.run([target.tool("size"), *map(str, objects)], capture_output=True, text=True, check=True)
    totals = [0, 0, 0]
    for line in size.stdout.splitlines()[1:]:
        parts = line.split()
        for i in range(3):
            totals[i] += int(parts[i])
    external = external_symbols(objects, target)
    doubles = [u for u in external if DOUBLE_SYMBOLS.match(u)]
    bad = target.single_fpu and bool(doubles)
    lines = [f"mode image, {target.name}: .text {totals[0]} B, .data {totals[1]} B, .bss {totals[2]} B "
             f"(the design's two objects, -O2)",
             f"  undefined symbols: {', '.join(external) or 'none'}"]
    if stack:
        lines.append("  stack, worst path in the design's objects (-fstack-usage, -fcallgraph-info; C library calls "
                     "not counted): " + ", ".join(f"{u.function} {u.bytes} B"
                                                  + ("" if u.bounded else " (unbounded)") for u in stack))
    if bad:
        lines.append(f"FAIL double-precision arithmetic on a single-precision FPU: {', '.join(doubles)}")
    lines.append(f"{0 if bad else 1} passed, {1 if bad else 0} failed")
    return ModeResult("image", 0 if bad else 1, 1 if bad else 0, "\n".join(lines), 0)


def _stack(low, c_dir: Path, base: Path, tgt: Target) -> list:
    obj = base / f"stack-{tgt.name}"
    sources = [c_dir / f"{low.prefix}.c", c_dir / f"{low.prefix}_casadi.c"]
    names = [f"{low.prefix}_{fn}_float" for fn in API_FUNCTIONS]
    usage = stack_usage(CC, _target_flags(c_dir, obj, tgt), sources, obj, names)
    for u, fn in zip(usage, API_FUNCTIONS):
        u.function = fn
    return usage


def run_target_harness(design, target: str, n_random: int = 20, steps: int = 500, method: str = "rk4",
                       work: str | Path | None = None) -> HarnessResult:
    """Cross-compile, run on QEMU, compare with Python and with the host float build (see the module doc)."""
    if target not in TARGETS:
        raise HarnessBuildError(f"unknown target {target!r} (known: {', '.join(TARGETS)})")
    missing = missing_tools()
    if missing:
        raise HarnessBuildError(f"--target {target} needs {', '.join(missing)} on PATH (Debian: gcc-arm-none-eabi, "
                                "libnewlib-arm-none-eabi, qemu-system-arm)")
    tgt = TARGETS[target]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work) if work else Path(tmp)
        low = lower(design, method)
        c_dir = base / "c"
        generate([design], c_dir, method)
        elf, objects = _compile_target(low, c_dir, base / f"obj-{target}", tgt)
        host = compile_harness(low, c_dir, base / "obj-host-float" / "harness", "float",
                               extra=("-ffp-contract=off",))
        vec = base / "vectors-float.txt"
        records = build_vectors(low, "float", n_random)
        write_vectors(vec, low, records, "float")
        setup = ClosedLoopSetup(tuple(design.x0), tuple(design.xi0), design.vector_defaults,
                                tuple(design.plant.numeric_values), steps=steps, tol=CLOSED_LOOP_TOL["float"])
        loop = base / "closed-loop-float.txt"
        write_closed_loop(loop, setup, simulate(low, setup))
        on_target = _qemu(tgt, elf, "vectors", str(vec), "dump")
        on_host = _run_mode(host, "vectors", vec, "dump")
        modes = [on_target, _identical(on_host, on_target, tgt, low, records),
                 _qemu(tgt, elf, "closed-loop", str(loop)), _qemu(tgt, elf, "api"),
                 image_report(objects, tgt, _stack(low, c_dir, base, tgt))]
        on_target.output = "\n".join(ln for ln in on_target.output.splitlines() if not ln.startswith("= "))
        return HarnessResult(design.name, f"float, {target}", modes)

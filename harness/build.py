"""Compile the harness for one design, with its plant generated to C, by the system C compiler (-Werror)."""

from __future__ import annotations

import os
import shutil
import subprocess
from functools import cache
from importlib import resources
from pathlib import Path

import casadi as ca

from codegen.casadi_c import clean
from codegen.sampled import plant_rk4
from codegen.toolchain import STD_FLAGS, STRICT_FLAGS, WARN_FLAGS
from design.errors import RbsteerError

__all__ = ["find_compiler", "supports", "compile_harness", "write_plant_c", "harness_units", "link_program",
           "PLANT_FUNCTION", "SANITIZE_FLAGS", "HarnessBuildError", "write_function_c"]

#: The C name of the plant's RK4 step in the harness.
PLANT_FUNCTION = "rbsteer_plant_rk4"
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")


class HarnessBuildError(RbsteerError):
    """The C compiler is missing or refused the sources."""


def find_compiler() -> str:
    """$CC, else cc, gcc or clang on PATH."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return cand
    raise HarnessBuildError("no C compiler found (set CC, or install gcc or clang)")


@cache
def supports(cc: str, flag: str) -> bool:
    """Does ``cc`` accept ``flag`` without a warning?"""
    run = subprocess.run([cc, flag, "-Werror", "-E", "-x", "c", os.devnull],
                         capture_output=True, text=True, check=False)
    return run.returncode == 0


def write_plant_c(plant, c_dir: Path) -> int:
    """The plant's RK4 step (one step of h, the input held) as C in double, by CasADi's code generator.

    The closed-loop mode integrates the plant with it, so the harness computes the
    same operations as the Python reference (codegen.sampled.plant_rk4). Returns
    the number of plant parameters.
    """
    write_function_c(plant_rk4(plant, 1, PLANT_FUNCTION), c_dir)
    return len(plant.params)


def write_function_c(f: ca.Function, c_dir: Path) -> None:
    """CasADi Function ``f`` as ``<name>.c`` and ``<name>.h`` in ``c_dir``: CasADi's C in double, cleaned as the
    generated controllers' is (`codegen.casadi_c.clean`), for a harness program to call."""
    name = f.name()
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double", "casadi_int": "int",
                                        "with_export": False})
    cg.add(f)
    c_dir = Path(c_dir)
    cg.generate(str(c_dir) + "/")
    src, hdr = c_dir / f"{name}.c", c_dir / f"{name}.h"
    out = clean(src.read_text(), hdr.read_text(), [name], hdr.name, real="double", includes=(), symbol_macro=None)
    src.write_text(out.source)
    hdr.write_text(out.header)


def compile_harness(low, c_dir: Path, out: Path, real: str = "double", cc: str | None = None,
                    sanitize: bool = False, opt: str = "-O2", extra: tuple = ()) -> Path:
    """Build ``out`` from the design's generated C in ``c_dir``, the plant's C and harness/harness.c."""
    cc = cc or find_compiler()
    c_dir, out = Path(c_dir), Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    npp = write_plant_c(low.design.plant, out.parent)
    harness_c = resources.files("harness").joinpath("harness.c")
    common = [*STD_FLAGS, *WARN_FLAGS, "-Werror", opt, f"-DRBSTEER_REAL={real}", f"-I{c_dir}", f"-I{out.parent}",
              *extra]
    if sanitize:
        common += SANITIZE_FLAGS
    return link_program(cc, common, harness_units(low, c_dir, out.parent, Path(str(harness_c)), npp), out, sanitize)


def harness_units(low, c_dir: Path, obj_dir: Path, program: Path, npp: int, defines=()) -> list:
    """(source, flags) of a harness program: the design's two files (strict flags, exactly as a firmware
    build compiles them), the plant's C (double whatever the controller's precision) and ``program``
    with the design's names defined."""
    prefix = low.prefix
    strict = list(STRICT_FLAGS)
    return [(Path(c_dir) / f"{prefix}.c", strict), (Path(c_dir) / f"{prefix}_casadi.c", strict),
            (Path(obj_dir) / f"{PLANT_FUNCTION}.c", []),
            (program, [f"-DRBS={prefix}", f"-DRBS_UP={prefix.upper()}", f'-DRBS_HEADER="{prefix}.h"',
                       f"-DRBS_NPP={npp}", *defines])]


def link_program(cc: str, common, units, out: Path, sanitize: bool = False) -> Path:
    """Compile each (source, flags) of ``units`` with ``common`` beside ``out``, and link them into ``out``."""
    objects = []
    for src, extra in units:
        obj = out.parent / (src.stem + ".o")
        _run([cc, *common, *extra, "-c", str(src), "-o", str(obj)], src)
        objects.append(str(obj))
    _run([cc, *(SANITIZE_FLAGS if sanitize else ()), *objects, "-o", str(out), "-lm"], out)
    return out


def _run(cmd, what):
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if run.returncode != 0:
        msg = (run.stderr or run.stdout).strip().splitlines()
        raise HarnessBuildError(f"compiling {Path(str(what)).name} failed: " + " | ".join(msg[:6]))

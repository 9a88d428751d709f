"""Compile the harness for one design, with its plant generated to C, by the system C compiler (-Werror)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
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
           "PLANT_FUNCTION", "SANITIZE_FLAGS", "HarnessBuildError", "write_function_c", "objects_folder", "kept_object"]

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


def objects_folder() -> Path | None:
    """Where the harness programs' objects are kept by what they are compiled from (`kept_object`): ``objects``
    in rbsteer's cache folder (`design.cache_folder`), so that a later build of the same C reuses them (an NMPC's
    CasADi file takes seconds at -O2); None with ``RBSTEER_CACHE=off``: each build compiles its own."""
    from design.cache_folder import cache_dir, enabled

    return cache_dir() / "objects" if enabled() else None


@cache
def _compiler_id(cc: str) -> str:
    """The compiler by what it is: its resolved path and its ``--version`` banner (cc and gcc are one)."""
    exe = shutil.which(cc) or cc
    run = subprocess.run([exe, "--version"], capture_output=True, text=True, check=False)
    return f"{os.path.realpath(exe)}\n{run.stdout}"


@contextlib.contextmanager
def _lock(obj: Path):
    """An exclusive lock on ``obj``'s build among processes (POSIX ``flock`` on a file beside it; none elsewhere)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: two builders may both compile it, each renaming a whole object into place
        yield
        return
    with open(f"{obj}.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def kept_object(cmd, src: Path, objects: Path, folders: dict, headers: bytes, cwd=None,
                run=None) -> tuple[Path, bool]:
    """``(object, reused)``: ``cmd`` (a compile of ``src``, all but its ``-o``) built into ``objects`` under the
    hash of what it is compiled from: the command with each folder of ``folders`` (path -> placeholder) written
    as its placeholder, the compiler's path and banner, the source's bytes and ``headers`` (every header it may
    include). A later build of the same C anywhere reuses it; another process building the same object is
    waited for; an object is renamed into place whole or not at all. The command must leave no folder in the
    object (no ``-g`` without a prefix map; a source compiled by name in ``cwd``), so that it is the same
    wherever it was built. ``run(cmd, src, cwd)`` compiles (default: this module's, which raises
    `HarnessBuildError` naming the file)."""
    keyed = "\0".join(map(str, cmd))
    for folder, placeholder in sorted(folders.items(), key=lambda kv: -len(str(kv[0]))):  # a nested folder first
        keyed = keyed.replace(str(folder), placeholder)
    digest = hashlib.sha256((keyed + _compiler_id(str(cmd[0]))).encode() + Path(src).read_bytes() + headers)
    obj = (Path(objects) / f"{Path(src).stem}-{digest.hexdigest()[:16]}.o").absolute()
    Path(objects).mkdir(parents=True, exist_ok=True)
    with _lock(obj):
        if obj.exists():
            return obj, True
        tmp = Path(f"{obj}.{os.getpid()}.tmp")
        (run or _run)([*map(str, cmd), "-o", str(tmp)], src, cwd=cwd)
        tmp.replace(obj)
    return obj, False


_INCLUDED = re.compile(rb'^\s*#\s*include\s+"([^"]+\.c)"', re.M)


def _headers(folders, src: Path | None = None) -> bytes:
    """The bytes of every header in ``folders``, and of every .c file that ``src`` includes (a solver's sources,
    rbsteer_daqp.c) found in them, by name and content, in a fixed order."""
    paths = {p for f in folders for p in Path(f).glob("*.h")}
    if src is not None:
        for name in _INCLUDED.findall(Path(src).read_bytes()):
            paths |= {Path(f) / name.decode() for f in folders if (Path(f) / name.decode()).is_file()}
    paths = sorted(paths, key=lambda p: (p.name, str(p)))
    return b"".join(p.name.encode() + b"\0" + p.read_bytes() for p in paths)


def link_program(cc: str, common, units, out: Path, sanitize: bool = False) -> Path:
    """Compile each (source, flags) of ``units`` with ``common`` beside ``out``, and link them into ``out``.

    Each object is kept in `objects_folder` by what it is compiled from (`kept_object`: each source compiled
    by name in its own folder, the folders of ``-I`` and of the sources keyed as placeholders), unless the
    cache is off or the flags ask for debug information (``-g``, which would hold the folder); a kept object
    the linker refuses is compiled again."""
    out = Path(out).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    kept = objects_folder()
    for attempt in (1, 2):
        objects, reused = [], []
        for src, extra in units:
            src = Path(src).absolute()
            flags = [_absolute_include(f) for f in (*common, *extra)]
            if kept is None or "-g" in flags:
                obj = out.parent / (src.stem + ".o")
                _run([cc, *flags, "-c", str(src), "-o", str(obj)], src)
            else:
                includes = [f[2:] for f in flags if f.startswith("-I")] + [str(src.parent)]
                folders = {f: f"<folder{i}>" for i, f in enumerate(dict.fromkeys(includes))}  # by place
                obj, hit = kept_object([cc, *flags, "-c", src.name], src, kept, folders, _headers(includes, src),
                                       cwd=src.parent)
                if hit:
                    reused.append(obj)
            objects.append(str(obj))
        try:
            _run([cc, *(SANITIZE_FLAGS if sanitize else ()), *objects, "-o", str(out), "-lm"], out)
            return out
        except HarnessBuildError:
            if attempt == 2 or not reused:
                raise
            for obj in reused:  # a kept object the linker refuses (damaged in the cache): never trusted, rebuilt
                obj.unlink(missing_ok=True)
    raise AssertionError("unreachable")


def _absolute_include(flag: str) -> str:
    """``-I<folder>`` with the folder made absolute (the sources compile in their own folders); others as given."""
    return f"-I{Path(flag[2:]).absolute()}" if flag.startswith("-I") else flag


def _run(cmd, what, cwd=None):
    run = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=cwd)
    if run.returncode != 0:
        msg = (run.stderr or run.stdout).strip().splitlines()
        raise HarnessBuildError(f"compiling {Path(str(what)).name} failed: " + " | ".join(msg[:6]))

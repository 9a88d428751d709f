"""generated_c/ as a firmware team uses it: strict flags on any compiler and target, the precision guard,
headers alone and from C++."""

import shutil
import subprocess
from pathlib import Path

import pytest

from codegen.lowering import c_prefix, lower
from design.library import ALL, BUILTIN, COMPOSITIONS, builtin

pytestmark = pytest.mark.c
ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "generated_c"
PREFIXES = [lower(builtin(n)).prefix for n in BUILTIN]
#: Every built-in validated in each precision: what the Makefile builds for REAL=double and REAL=float.
#: Every built-in validated in each precision, and each composition validated in it (its glue, beside its parts).
_EVERY = [builtin(n) for n in ALL] + [make() for make in COMPOSITIONS.values()]
IN_PRECISION = {r: sorted(c_prefix(d) for d in _EVERY if r in d.precisions) for r in ("double", "float")}
#: The NMPC designs and the compositions of them: built in double only (their C refuses float;
#: tests/test_nmpc.py shows it).
DOUBLE_ONLY = [c_prefix(d) for d in _EVERY if d.precisions == ("double",)]
#: Their files, which no float build holds: the API file refuses float, and the CasADi file is built with it.
DOUBLE_ONLY_FILES = {stem for prefix in DOUBLE_ONLY for stem in (prefix, f"{prefix}_casadi")}
#: The issue's flag set, and no other warning flag: what a firmware build turns on.
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wdouble-promotion", "-Wconversion", "-Wshadow",
          "-Wstrict-prototypes", "-Wmissing-prototypes", "-Werror"]
TARGETS = {
    "host": [],
    "cortex-m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
    "cortex-m0": ["-mcpu=cortex-m0", "-mthumb"],
}
ARM_GCC = "arm-none-eabi-gcc"


def _compilers(target):
    if target == "host":
        return ["gcc", "clang"]
    return [ARM_GCC, "clang"]  # clang cross-compiles the objects with --target=arm-none-eabi


def _flags(cc, target):
    arch = list(TARGETS[target])
    if target != "host" and cc == "clang":
        arch = ["--target=arm-none-eabi", *arch, "-ffreestanding"]
        if shutil.which(ARM_GCC) is None:
            return None
        libc = subprocess.run([ARM_GCC, "-print-file-name=libc.a"], capture_output=True, text=True).stdout.strip()
        arch.append(f"-isystem{Path(libc).resolve().parents[1] / 'include'}")  # newlib's headers
    return arch


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc, target", [(cc, t) for t in TARGETS for cc in _compilers(t)])
def test_every_file_compiles_clean_under_strict_flags_and_no_other(tmp_path, strict_make, cc, target, real):
    """Every C file, under the strict flags and the target's, with nothing on stderr: the Makefile's build of
    the folder (it compiles each file with exactly these flags: `test_the_makefile_compiles_every_file_alike`),
    shared with the other tests that build it, and the files its precision's build leaves out, but a double-only
    design's in float (`DOUBLE_ONLY_FILES`)."""
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} is not installed (Debian: {'gcc-arm-none-eabi' if 'arm' in cc else cc})")
    arch = _flags(cc, target)
    if arch is None:
        pytest.skip(f"clang for {target} needs newlib's headers from {ARM_GCC}, which is not installed")
    made = strict_make(cc, real, arch)
    assert made.returncode == 0 and not made.stderr, f"{cc} {target} {real}:\n{made.stderr}"
    built = {p.stem for p in made.folder.glob("*.o")}
    for src in sorted(COMMITTED.glob("*.c")):
        if (real == "float" and src.stem in DOUBLE_ONLY_FILES) or src.stem in built:
            continue
        run = subprocess.run([cc, *STRICT, *arch, f"-DRBSTEER_REAL={real}", f"-I{COMMITTED}", "-c", str(src),
                              "-o", str(tmp_path / (src.stem + ".o"))], capture_output=True, text=True)
        assert run.returncode == 0 and not run.stderr, f"{cc} {target} {real} {src.name}:\n{run.stderr}"


def test_the_makefile_compiles_every_file_alike(strict_make):
    """Every compile rule of the Makefile is ``$(CC) $(ALL_CFLAGS) -c $< -o $@``, and ALL_CFLAGS is the strict
    set (CFLAGS and STRICT_CFLAGS), the target's flags and the precision: so its build under the strict CFLAGS
    is every file compiled with exactly the strict flags, which the test above relies on."""
    text = (COMMITTED / "Makefile").read_text()
    recipes = [line.strip() for line in text.splitlines() if line.startswith("\t") and "$(CC)" in line]
    assert recipes and set(recipes) == {"$(CC) $(ALL_CFLAGS) -c $< -o $@"}
    assert "ALL_CFLAGS = $(CFLAGS) $(STRICT_CFLAGS) $(ARCH_FLAGS) $(EXTRA_CFLAGS) -DRBSTEER_REAL=$(REAL)" in text
    strict = next(line for line in text.splitlines() if line.startswith("STRICT_CFLAGS ?="))
    assert sorted(strict_make.cflags.split() + strict.split("?=")[1].split()) == sorted(STRICT)


def test_the_makefile_builds_a_folder_per_precision_with_arch_flags(tmp_path):
    """EXTRA_CFLAGS are added to the flags; each precision builds into its own folder, switching REAL builds the
    other precision rather than reusing objects, and switching back finds its folder up to date."""
    build = tmp_path / "b"

    def make(real, *extra):
        return subprocess.run(["make", "-C", str(COMMITTED), f"BUILD={build}", f"REAL={real}", *extra],
                              capture_output=True, text=True)

    for real in ("double", "float"):
        run = make(real, "EXTRA_CFLAGS=-Werror -DRBSTEER_TEST_EXTRA=1")
        assert run.returncode == 0 and not run.stderr, run.stderr
        assert "Nothing to be done" not in run.stdout and "-DRBSTEER_TEST_EXTRA=1" in run.stdout
        assert sorted(p.name for p in (build / real).glob("*.a")) == [f"lib{p}.a" for p in IN_PRECISION[real]]
    again = make("double", "EXTRA_CFLAGS=-Werror -DRBSTEER_TEST_EXTRA=1")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout


@pytest.mark.skipif(shutil.which(ARM_GCC) is None, reason=f"{ARM_GCC} is not installed (Debian: gcc-arm-none-eabi)")
def test_m4f_float_build_has_no_double_arithmetic(strict_make):
    run = strict_make(ARM_GCC, "float", TARGETS["cortex-m4f"])
    assert run.returncode == 0 and not run.stderr, run.stderr
    nm = shutil.which("arm-none-eabi-nm") or "nm"
    libs = list(run.folder.glob("*.a"))
    assert sorted(p.name for p in libs) == [f"lib{p}.a" for p in IN_PRECISION["float"]]
    for lib in libs:
        syms = subprocess.run([nm, str(lib)], capture_output=True, text=True, check=True).stdout.split()
        bad = [s for s in syms if s.startswith("__aeabi_d") or s in ("__aeabi_f2d", "sqrt", "pow", "fabs")]
        assert not bad, f"double arithmetic in {lib.name}: {bad}"


def test_a_float_caller_does_not_link_against_the_double_library(tmp_path, strict_make):
    """The precision guard: mixing fails at link time, naming the precision."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    run = strict_make(cc, "double")
    assert run.returncode == 0, run.stderr
    prefix = PREFIXES[-1]
    main_c = tmp_path / "main.c"
    main_c.write_text(f'#include "{prefix}.h"\nint main(void)\n{{\n    {prefix}_params p;\n'
                      f"    return {prefix}_params_default(&p);\n}}\n")
    lib = str(run.folder / f"lib{prefix}.a")

    def link(real):
        return subprocess.run([cc, "-std=c99", f"-DRBSTEER_REAL={real}", f"-I{COMMITTED}", str(main_c), lib, "-lm",
                               "-o", str(tmp_path / f"main-{real}")], capture_output=True, text=True)

    assert link("double").returncode == 0
    mixed = link("float")
    assert mixed.returncode != 0
    assert f"{prefix}_params_default_float" in mixed.stderr


@pytest.mark.parametrize("header", sorted(p.name for p in COMMITTED.glob("*.h")))
def test_each_header_compiles_alone_in_c_and_cpp17(tmp_path, header):
    src = tmp_path / "one.c"
    src.write_text(f'#include "{header}"\nint rbsteer_test_one(void);\nint rbsteer_test_one(void) {{ return 0; }}\n')
    run = subprocess.run(["cc", *STRICT, f"-I{COMMITTED}", "-c", str(src), "-o", str(tmp_path / "one.o")],
                         capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr
    cxx = shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        pytest.skip("no C++ compiler (g++ or clang++) for the C++17 check")
    cpp = tmp_path / "one.cpp"
    cpp.write_text(f'#include "{header}"\nint main() {{ return 0; }}\n')
    run = subprocess.run([cxx, "-std=c++17", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{COMMITTED}", "-c",
                          str(cpp), "-o", str(tmp_path / "one-cpp.o")], capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr


def test_a_cpp17_program_links_the_c_library(tmp_path, strict_make):
    cxx = shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        pytest.skip("no C++ compiler (g++ or clang++)")
    made = strict_make(shutil.which("cc") or shutil.which("gcc") or shutil.which("clang"), "double")
    assert made.returncode == 0, made.stderr
    prefix = PREFIXES[-1]
    cpp = tmp_path / "main.cpp"
    cpp.write_text(f'#include "{prefix}.h"\nint main()\n{{\n    {prefix}_params p;\n    {prefix}_state s;\n'
                   f"    return {prefix}_params_default(&p) | {prefix}_init(&s);\n}}\n")
    exe = tmp_path / "main"
    run = subprocess.run([cxx, "-std=c++17", "-Wall", "-Wextra", "-Werror", f"-I{COMMITTED}", str(cpp),
                          str(made.folder / f"lib{prefix}.a"), "-o", str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert subprocess.run([str(exe)]).returncode == 0


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_cmake_builds_installs_and_find_package_works(tmp_path):
    build, prefix_dir = tmp_path / "build", tmp_path / "install"

    def cmake(*args):
        run = subprocess.run(["cmake", *args], capture_output=True, text=True)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        return run

    cmake("-S", str(COMMITTED), "-B", str(build), "-DRBSTEER_REAL=float", "-DRBSTEER_STRICT_WARNINGS=ON")
    cmake("--build", str(build))
    cmake("--install", str(build), "--prefix", str(prefix_dir))
    prefix = PREFIXES[-1]
    app = tmp_path / "app"
    app.mkdir()
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\nfind_package(rbsteer REQUIRED)\n"
        f"add_executable(app main.c)\ntarget_link_libraries(app PRIVATE rbsteer::{prefix})\n")
    (app / "main.c").write_text(  # float reaches the caller as a PUBLIC definition: this links only if so
        f'#include "{prefix}.h"\nint main(void)\n{{\n    {prefix}_params p;\n'
        f"    return sizeof(rbsteer_real) != sizeof(float) || {prefix}_params_default(&p) != RBSTEER_OK;\n}}\n")
    cmake("-S", str(app), "-B", str(app / "build"), f"-DCMAKE_PREFIX_PATH={prefix_dir}")
    cmake("--build", str(app / "build"))
    assert subprocess.run([str(app / "build" / "app")]).returncode == 0


@pytest.mark.skipif(shutil.which("cmake") is None or shutil.which(ARM_GCC) is None,
                    reason=f"needs cmake and {ARM_GCC} (Debian: cmake, gcc-arm-none-eabi)")
def test_cmake_cross_compiles_with_the_toolchain_file(tmp_path):
    build = tmp_path / "m4f"
    run = subprocess.run(["cmake", "-S", str(COMMITTED), "-B", str(build), "-DRBSTEER_REAL=float",
                          f"-DCMAKE_TOOLCHAIN_FILE={COMMITTED / 'arm-none-eabi.cmake'}",
                          "-DRBSTEER_STRICT_WARNINGS=ON"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    run = subprocess.run(["cmake", "--build", str(build)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-2000:]
    assert len(list(build.glob("*.a"))) == len(IN_PRECISION["float"])

"""Shared fixtures: the built-in designs, and designs built to fail a check."""

from __future__ import annotations

import dataclasses
import shutil

import pytest

from design.library import BUILTIN, builtin

BUILTIN_NAMES = tuple(BUILTIN)


@pytest.fixture(scope="session", autouse=True)
def _verdict_cache(tmp_path_factory):
    """No verdict cache (design.cache) in the tests, which patch checks at run time (no key can see that),
    and a folder of their own should one turn it on (tests/test_cache.py): never the user's."""
    import os

    saved = {k: os.environ.get(k) for k in ("RBSTEER_CACHE", "RBSTEER_CACHE_DIR", "RBSTEER_JOBS")}
    os.environ["RBSTEER_CACHE"] = "off"
    os.environ["RBSTEER_JOBS"] = "1"  # the test workers (pytest-xdist) already take the cores
    os.environ["RBSTEER_CACHE_DIR"] = str(tmp_path_factory.mktemp("verdicts"))
    yield
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="session", autouse=True)
def _shared_objects(tmp_path_factory):
    """The harness programs' objects kept for the whole run in one folder for every test process (pytest-xdist's
    workers), though the cache is off (`_verdict_cache`): an object is keyed by what it is compiled from, so no
    patched Python can make a kept one wrong, and an NMPC's CasADi file, which a dozen tests build, is compiled
    once (`harness.build.kept_object`). tests/test_harness.py checks the folder with the cache off and on."""
    import os

    import harness.build

    base = tmp_path_factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "objects"
    original = harness.build.objects_folder
    harness.build.objects_folder = lambda: shared
    yield original
    harness.build.objects_folder = original


@pytest.fixture(autouse=True)
def _sigint_is_pythons():
    """SIGINT is Python's KeyboardInterrupt in every test, whatever the run inherited: a shell starts a background
    job (``pytest &``) with SIGINT ignored, which Python then keeps, and the tests that send this process SIGINT
    (a Ctrl-C mid-write, mid-CVODES) would see nothing arrive. Put back as it was after each test."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.fixture(scope="session")
def builtin_designs():
    return [builtin(n) for n in BUILTIN_NAMES]


@pytest.fixture(scope="session")
def builtin_verdicts(builtin_designs, tmp_path_factory):
    """A verdict cache folder holding the claims of every design of the registry (`design.library.ALL`: every
    kind, the paper's claims with them), decided once for the whole run: by the first test process
    (pytest-xdist worker) that asks, under a lock, the others reading it; and the claims of
    ``builtin_designs`` from it. Decided before any test patches a check (a session fixture), with the checks
    as they are."""
    import os

    from filelock import FileLock

    from design.library import ALL
    from design.verify import verify

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # xdist: the workers' common folder
    folder = shared / "builtin-verdicts"
    with FileLock(str(folder) + ".lock"):
        saved = os.environ.pop("RBSTEER_CACHE"), os.environ["RBSTEER_CACHE_DIR"]
        os.environ["RBSTEER_CACHE_DIR"] = str(folder)
        try:
            verify([builtin(n) for n in ALL])  # what the commands over every built-in read
            claims = verify(builtin_designs)
        finally:
            os.environ["RBSTEER_CACHE"], os.environ["RBSTEER_CACHE_DIR"] = saved
    return folder, claims


@pytest.fixture(scope="session")
def builtin_ledger(builtin_verdicts):
    """Every claim of every built-in design (`builtin_verdicts`)."""
    return builtin_verdicts[1]


@pytest.fixture
def with_builtin_verdicts(builtin_verdicts, monkeypatch):
    """The verdict cache on, in the folder of `builtin_verdicts`: a test of a command over every built-in reads
    their claims rather than deciding them again (it patches no check)."""
    monkeypatch.delenv("RBSTEER_CACHE", raising=False)
    monkeypatch.setenv("RBSTEER_CACHE_DIR", str(builtin_verdicts[0]))


@pytest.fixture(params=BUILTIN_NAMES)
def any_design(request):
    return builtin(request.param)


def flip_update_sign(design, index: int, name: str | None = None):
    """A copy of ``design`` whose update law ``index`` has its sign flipped."""
    original = design.update

    def update(x, xi, p):
        out = list(original(x, xi, p))
        out[index] = -out[index]
        return tuple(out)

    return dataclasses.replace(design, update=update, name=name or f"{design.name}-flipped")


@pytest.fixture
def flipped():
    return flip_update_sign


def pytest_collection_modifyitems(config, items):
    """The C tier (marker `c`) needs a C compiler; skip it, saying so, only where there is none."""
    if any(shutil.which(c) for c in ("cc", "gcc", "clang")):
        return
    skip = pytest.mark.skip(reason="no C compiler on PATH (cc, gcc or clang): the C tier cannot run here")
    for item in items:
        if "c" in item.keywords:
            item.add_marker(skip)


@dataclasses.dataclass(frozen=True)
class MakeRun:
    """One ``make`` of generated_c/: its exit code, what it wrote on stderr, and the folder of its objects."""

    returncode: int
    stderr: str
    folder: object  # pathlib.Path: BUILD/REAL, the objects and libraries


#: The Makefile's CFLAGS with -Werror: with its own STRICT_CFLAGS, the firmware tests' strict set
STRICT_MAKE_CFLAGS = "-std=c99 -O2 -Wall -Wextra -Wpedantic -Werror"


@pytest.fixture(scope="session")
def strict_make(tmp_path_factory):
    """``strict_make(cc, real, arch=())``: `MakeRun` of generated_c/'s Makefile with ``CC=cc``, ``REAL=real``,
    `STRICT_MAKE_CFLAGS` and ``ARCH_FLAGS=arch``, built once for the whole run: by the first test process
    (pytest-xdist worker) that asks, under a lock, the others reading its result. The same compiler (by its
    resolved path and its version banner), precision and flags give the same objects, so the tests that
    compile the whole folder (clean under the strict flags, no heap, the float build single precision, a C++
    caller) share one build."""
    import hashlib
    import json
    import os
    import subprocess
    from pathlib import Path

    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    committed = Path(__file__).resolve().parents[1] / "generated_c"

    def build(cc: str, real: str, arch=()) -> MakeRun:
        exe = shutil.which(cc)
        if exe is None:
            pytest.skip(f"{cc} is not installed")
        flags = " ".join(arch)
        # the compiler by what it is (cc and gcc are one), also behind a wrapper such as ccache: its path and banner
        banner = subprocess.run([exe, "--version"], capture_output=True, text=True, check=False).stdout
        tag = hashlib.sha256(f"{os.path.realpath(exe)}|{banner}|{real}|{flags}".encode()).hexdigest()[:16]
        folder = shared / f"make-{tag}"
        with FileLock(str(folder) + ".lock"):
            result = folder / "result.json"
            if not result.is_file():
                folder.mkdir(parents=True, exist_ok=True)
                cross = "arm-none-eabi" in f"{cc} {flags}" and shutil.which("arm-none-eabi-ar")
                run = subprocess.run(["make", "-s", "-C", str(committed), f"CC={cc}", f"REAL={real}",
                                      f"CFLAGS={STRICT_MAKE_CFLAGS}", f"ARCH_FLAGS={flags}", f"BUILD={folder}",
                                      *(["AR=arm-none-eabi-ar"] if cross else [])],
                                     capture_output=True, text=True, check=False)
                result.write_text(json.dumps({"returncode": run.returncode, "stderr": run.stderr}))
            done = json.loads(result.read_text())
        return MakeRun(done["returncode"], done["stderr"], folder / real)

    build.cflags = STRICT_MAKE_CFLAGS
    return build

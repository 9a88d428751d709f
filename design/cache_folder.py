"""What rbsteer's caches share, light enough to import without SymPy: their folder, their switch, and the
digests of the source and the libraries that every key holds.

The folder is ``$XDG_CACHE_HOME/rbsteer/verdicts`` (by default ``~/.cache/rbsteer/verdicts``), or
the one ``RBSTEER_CACHE_DIR`` names; never the project tree. ``RBSTEER_CACHE=off`` turns every
cache off.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from functools import cache
from importlib import metadata
from pathlib import Path

__all__ = ["cache_dir", "enabled", "sources", "versions", "write_entry"]

#: The files of a package whose bytes a key holds.
SOURCE_SUFFIXES = (".py", ".c", ".h", ".j2", ".ld")
SOURCE_NAMES = ("Makefile", "CMakeLists.txt")


def cache_dir() -> Path:
    """The cache folder: the verdicts (`design.cache`), with the build's records and the kept outputs in it."""
    if os.environ.get("RBSTEER_CACHE_DIR"):
        return Path(os.environ["RBSTEER_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rbsteer" / "verdicts"


def enabled() -> bool:
    """False when ``RBSTEER_CACHE=off`` is in the environment."""
    return os.environ.get("RBSTEER_CACHE", "").lower() != "off"


@cache
def sources(*packages: str) -> str:
    """A digest of the source files of ``packages`` (``design``, ``codegen``, ...: rbsteer's own, beside
    this one), their paths and bytes."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for package in packages:
        for path in sorted((root / package).rglob("*")):
            if path.suffix in SOURCE_SUFFIXES or path.name in SOURCE_NAMES:
                h.update(path.relative_to(root).as_posix().encode())
                h.update(path.read_bytes())
    return h.hexdigest()


@cache
def versions() -> str:
    """Python's version and rbsteer's, SymPy's, CasADi's and NumPy's."""
    out = [sys.version]
    for dist in ("rbsteer", "sympy", "casadi", "numpy"):
        try:
            out.append(f"{dist} {metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            out.append(f"{dist} absent")
    return "\n".join(out)


def write_entry(path: Path, entry) -> None:
    """Write ``entry`` as JSON to ``path`` whole or not at all (a temporary file renamed into place); a cache
    that cannot be written, or an entry that is not JSON, is skipped."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(entry, fh)
        os.replace(tmp, path)
    except (OSError, TypeError, ValueError):
        if tmp:
            try:
                os.unlink(tmp)
            except OSError:
                pass

"""`rbsteer build`'s stage records: a stage whose inputs did not change (by content key) is skipped.

Each stage of the build (generate, compile, one harness run per design and precision)
has a key, a SHA-256 of everything its result depends on, the way `design.cache` keys
verdicts: the designs' content (`design.cache.content`), the source of the packages
that compute it (``design``, ``codegen``, ``harness``), the libraries' versions, the
options, the compiler (its path and ``--version``) and, for the compile stage, the bytes
of every file it compiles. A record holds its key, the stage's summary line and, for
generate, the digest of every file it wrote: the stage is skipped only when the key
matches and those files are still as it left them. Records live beside the verdicts, in
``stages/`` of the user's cache folder (`design.cache.cache_dir`), never in the project
tree; one that cannot be read or parsed is a miss (the stage runs and writes it again).
``RBSTEER_CACHE=off`` runs every stage.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from functools import cache
from pathlib import Path

from design.cache import cache_dir, enabled
from design.cache import key as verdict_key
from design.cache_folder import sources, write_entry

__all__ = ["compiler_id", "file_digests", "folder_digest", "key", "recall", "remember"]

#: Bump to drop every record when the format of a record changes.
FORMAT = 1


@cache
def compiler_id(cc: str) -> str:
    """``cc`` and what ``cc --version`` says (a new compiler under the same name is a new key)."""
    try:
        run = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False, timeout=30)
        return f"{cc}\n{run.stdout}"
    except (OSError, subprocess.SubprocessError):
        return cc


def file_digests(paths) -> dict:
    """File name -> SHA-256 of its bytes (None for a file that cannot be read)."""
    out = {}
    for path in paths:
        try:
            out[Path(path).name] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:
            out[Path(path).name] = None
    return out


def folder_digest(folder: Path) -> str:
    """A digest of the regular files directly in ``folder`` (names and bytes; rbsteer's temporary files left out)."""
    files = sorted(p for p in Path(folder).iterdir() if p.is_file() and not p.name.startswith(".rbsteer-"))
    return hashlib.sha256(json.dumps(file_digests(files), sort_keys=True).encode()).hexdigest()


def key(stage: str, designs=(), *parts) -> str:
    """The key of ``stage`` over ``designs`` (each keyed as `design.cache.key` keys its verdicts) and ``parts``."""
    text = "\n".join([f"format {FORMAT}", stage, sources("design", "codegen", "harness"),
                      *(verdict_key(d, stage) for d in designs), *map(str, parts)])
    return hashlib.sha256(text.encode()).hexdigest()


def _path(stage: str, where) -> Path:
    name = hashlib.sha256(f"{stage}\n{Path(where).resolve()}".encode()).hexdigest()[:32]
    return cache_dir() / "stages" / f"{name}.json"


def recall(stage: str, where, k: str) -> dict | None:
    """The record of ``stage`` for ``where`` (its output folder) when its key is ``k``; None if there is none,
    the key differs, or the record cannot be read or parsed (never trusted)."""
    if not enabled():
        return None
    try:
        record = json.loads(_path(stage, where).read_text(encoding="utf-8"))
        if not isinstance(record, dict) or record.get("key") != k or not isinstance(record.get("summary"), str):
            return None
        files = record.get("files", {})
        if files and file_digests(Path(where) / name for name in files) != files:
            return None  # the stage's outputs were changed or removed since
        return record
    except Exception:  # missing, unreadable, truncated, tampered: run the stage
        return None


def remember(stage: str, where, k: str, summary: str, files=()) -> None:
    """Keep ``stage``'s record (its ``summary`` line, the digests of the ``files`` it wrote), written whole or
    not at all; a cache that cannot be written is skipped."""
    if not enabled():
        return
    write_entry(_path(stage, where), {"key": k, "summary": summary, "files": file_digests(files)})

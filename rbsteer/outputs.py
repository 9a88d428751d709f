"""A command's whole output kept by a key that needs no SymPy: `rbsteer verify` of built-in designs.

The verdicts of the built-in designs are a function of rbsteer's source (the designs, the
checks, the printing: the ``design`` and ``rbsteer`` packages) and of the libraries' versions
alone, so the text a run printed, and its exit status, can be kept under a key of those and
of the arguments, and printed again without importing SymPy or loading a design. Only runs
whose every ``--design`` was a built-in name are kept (a design file is a user's, its content
keyed by `design.cache`); nothing is kept or read with ``RBSTEER_CACHE=off`` or ``--no-cache``.
Entries sit in ``outputs/`` of the cache folder (`design.cache_folder`); one that cannot be
read or parsed is a miss.
"""

from __future__ import annotations

import hashlib
import json

from design.cache_folder import cache_dir, enabled, sources, versions, write_entry

__all__ = ["key", "recall", "keep"]

#: Bump to drop every entry when the format of an entry changes.
FORMAT = 1


def key(command: str, *args) -> str:
    """The key of ``command``'s output for ``args`` (its options as given)."""
    text = "\n".join([f"format {FORMAT}", command, json.dumps(args), sources("design", "rbsteer"), versions()])
    return hashlib.sha256(text.encode()).hexdigest()


def recall(k: str) -> tuple[str, int] | None:
    """(text, exit status) kept under ``k``, or None (none, unreadable, or the cache off)."""
    if not enabled():
        return None
    try:
        entry = json.loads((cache_dir() / "outputs" / f"{k}.json").read_text(encoding="utf-8"))
        if entry["key"] != k or not isinstance(entry["text"], str) or entry["code"] not in (0, 1):
            return None
        return entry["text"], entry["code"]
    except Exception:  # missing, unreadable, truncated, tampered: run the command
        return None


def keep(k: str, text: str, code: int) -> None:
    """Keep ``text`` and ``code`` under ``k``, written whole or not at all; a cache that cannot be written is
    skipped."""
    if not enabled():
        return
    write_entry(cache_dir() / "outputs" / f"{k}.json", {"key": k, "text": text, "code": code})

"""Files written whole or not at all: a temporary file beside each target, renamed into place.

A single file (`write_with`, `write_text`) is written to a temporary file in its
own folder and renamed over the target, so an interruption leaves the old file or
the new one, never a part. A set of files (`commit`) is staged first and renamed
into place together while SIGINT and SIGTERM are held back (`deferred_signals`),
with every replaced file kept until the last rename so that an error mid-way puts
the old set back: after any interruption the set is all old or all new. What no
process can survive (SIGKILL, a power cut) inside the few renames of a commit is
the one case that can leave a mix.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

from design.errors import RbsteerError

__all__ = ["TEMP_PREFIX", "write_with", "write_text", "commit", "deferred_signals", "fsync_file"]

#: Temporary files and staging folders start with this, so that a stray one is recognisable.
TEMP_PREFIX = ".rbsteer-"
_DEFERRED = (signal.SIGINT, signal.SIGTERM)


def _on_replace(target: Path) -> None:
    """Called after each rename of a commit: the deterministic hook the interruption tests use."""


def _mode() -> int:
    """The permissions a newly created file gets under the current umask (mkstemp's are 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system can sync a folder
        fsync_file(folder)


def _why(exc: OSError, what: str) -> RbsteerError:
    return RbsteerError(f"cannot write {what}: {exc.strerror or exc}")


def write_with(path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary path in ``path``'s folder, then rename it over ``path``.

    Whatever ``write`` does or raises, ``path`` holds its old content or the new one.

    Examples
    --------
    >>> import tempfile; from pathlib import Path
    >>> p = Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = write_with(p, lambda tmp: tmp.write_text("whole"))
    >>> p.read_text()
    'whole'
    """
    if str(path) == "":
        raise RbsteerError("an output file name is empty")
    path = Path(path)
    try:
        fd, name = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise _why(exc, str(path)) from None
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, _mode())
        fsync_file(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise _why(exc, str(path)) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    _fsync_dir(path.parent)
    return path


def write_text(path, text: str) -> Path:
    """``text`` written to ``path`` whole or not at all (UTF-8)."""
    return write_with(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


@contextlib.contextmanager
def deferred_signals():
    """Hold SIGINT and SIGTERM back for the body; deliver them, to the handlers before, after it.

    Only the main thread can install handlers; elsewhere the body runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: got.append(signum)) for s in _DEFERRED}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        for s in dict.fromkeys(got):
            signal.raise_signal(s)


def commit(pairs) -> None:
    """Rename each staged ``(new, target)`` over its target, all or none.

    Every ``new`` must be in a folder on the same file system as its target
    (`os.replace` is then atomic). Signals wait until the last rename is done.
    An error mid-way renames the replaced files back and raises `RbsteerError`.
    """
    pairs = [(Path(a), Path(b)) for a, b in pairs]
    if not pairs:
        return
    try:
        for new, _ in pairs:
            fsync_file(new)
        keep = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX + "old-", dir=pairs[0][0].parent))
    except OSError as exc:
        raise _why(exc, str(pairs[0][1].parent)) from None
    try:
        old = {}
        for i, (_, target) in enumerate(pairs):  # hard links of the old set: nothing changes yet
            if target.exists():
                old[target] = keep / str(i)
                try:
                    os.link(target, old[target])
                except OSError:  # no hard links here: a copy will do
                    old[target].write_bytes(target.read_bytes())
        done = []
        with deferred_signals():
            try:
                for new, target in pairs:
                    os.replace(new, target)
                    done.append(target)
                    _on_replace(target)
            except BaseException as exc:  # put the old set back, whatever stopped the renames
                for target in reversed(done):
                    if target in old:
                        os.replace(old[target], target)
                    else:
                        target.unlink()
                if isinstance(exc, OSError):
                    raise _why(exc, str(pairs[len(done)][1] if len(done) < len(pairs) else done[-1])) from None
                raise
        for folder in dict.fromkeys(t.parent for _, t in pairs):
            _fsync_dir(folder)
    except OSError as exc:
        raise _why(exc, str(pairs[0][1].parent)) from None
    finally:
        for f in keep.iterdir():
            f.unlink()
        keep.rmdir()

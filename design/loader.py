"""Find a design by built-in name or load it from a user's Python file."""

from __future__ import annotations

import contextlib
import math
import os
import runpy
import signal
import sys
import threading
import time
from pathlib import Path

from .errors import DesignError, RbsteerError
from .kind import ControllerKind
from .library import ALL, COMPOSITIONS, builtin

__all__ = ["DEFAULT_LOAD_TIMEOUT", "load_design", "load_designs", "one_line"]

#: Seconds a design file may take to run (and its ``design()`` to return) before it is refused.
DEFAULT_LOAD_TIMEOUT = 30.0
#: Characters of a user's exception message kept in the one line that reports it.
MESSAGE_CHARS = 300
#: After the time limit, the alarm repeats this often (s) until the file's code lets go ...
_REPEAT = 0.05
#: ... and for this long (s), after which a file that swallows every alarm is given up on (``on_stuck``).
GRACE = 2.0


#: `_run`'s answer for a file that defines no ``design``.
_MISSING = object()


class _TimeLimit(BaseException):
    """Raised inside a user's file when its time is up (a BaseException: ``except Exception`` passes it)."""


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` on one line: its lines joined by " / ", cut to ``limit`` characters."""
    text = " / ".join(part.strip() for part in str(text).splitlines() if part.strip())
    return text if limit is None or len(text) <= limit else text[: limit - 3] + "..."


def _message(exc: BaseException) -> str:
    """A user's exception message on one line, even if its ``__str__`` raises."""
    try:
        return one_line(str(exc), MESSAGE_CHARS)
    except BaseException:  # a user's __str__ may raise anything, even SystemExit
        return "(its message cannot be printed: its __str__ raised)"


def _describe(exc: BaseException) -> str:
    """``Type: message`` of a user's exception, on one line."""
    try:
        name = str(type(exc).__name__)
    except BaseException:
        name = "an exception"
    text = _message(exc)
    return f"{name}: {text}" if text else name


@contextlib.contextmanager
def _guarded(path: Path, timeout: float | None, on_stuck=None):
    """Run a user's code with a time limit, its folder importable, and Ctrl-C told apart from a
    KeyboardInterrupt the code raises itself. Yields a dict whose "sigint" says a real one arrived.

    Past the limit the alarm raises again every `_REPEAT` s; code that catches every one of them
    for `GRACE` s more gets ``on_stuck(message)`` called from the alarm (the command line's ends
    the process, with that one line: nothing else can stop such code)."""
    state = {"sigint": False, "armed": False, "expired": False}
    give_up = None if timeout is None else time.monotonic() + timeout + GRACE
    main = threading.current_thread() is threading.main_thread()
    folder = str(path.resolve().parent)
    sys.path.insert(0, folder)  # as `python FILE` does: a module beside the design file imports
    before = set(sys.modules)
    previous = {}
    if main:
        def on_sigint(signum, frame):
            state["sigint"] = True
            handler = previous[signal.SIGINT]
            if callable(handler):
                handler(signum, frame)
            elif handler != signal.SIG_IGN:
                raise KeyboardInterrupt

        def on_alarm(signum, frame):
            if state["armed"]:
                state["expired"] = True
                if on_stuck is not None and time.monotonic() > give_up:
                    on_stuck(f"design file {path} did not finish loading within {timeout:g} s (--load-timeout) "
                             f"and did not stop when told to")
                raise _TimeLimit

        previous[signal.SIGINT] = signal.signal(signal.SIGINT, on_sigint)
        if timeout is not None:
            previous[signal.SIGALRM] = signal.signal(signal.SIGALRM, on_alarm)
            state["armed"] = True
            signal.setitimer(signal.ITIMER_REAL, timeout, _REPEAT)
    try:
        yield state
    finally:
        state["armed"] = False
        if signal.SIGALRM in previous:
            signal.setitimer(signal.ITIMER_REAL, 0)
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        with contextlib.suppress(ValueError):
            sys.path.remove(folder)
        for name in set(sys.modules) - before:  # a helper beside this file is not the next file's
            if os.path.dirname(str(getattr(sys.modules.get(name), "__file__", None) or "")) == folder:
                sys.modules.pop(name, None)


def _run(path: Path, timeout: float | None, on_stuck=None):
    """The ``design`` value of a user's file (called if it is a function), `_MISSING` if it defines
    none; any failure of the file's code a DesignError."""
    where = f"design file {path}"
    try:
        with _guarded(path, timeout, on_stuck) as state:
            doing = "raised"
            try:
                ns = runpy.run_path(str(path), run_name="rbsteer_design")
                value = ns.get("design", _MISSING)
                if callable(value) and not isinstance(value, ControllerKind):
                    doing = "design() raised"
                    value = value()
                return value
            except _TimeLimit:
                raise
            except KeyboardInterrupt:
                if state["sigint"]:
                    raise  # Ctrl-C: the command is interrupted, the file is not at fault
                raise DesignError(f"{where} {doing} KeyboardInterrupt (a design file must not)") from None
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, (int, type(None))) else "..."
                raise DesignError(f"{where} called sys.exit({'' if code is None else code}) while loading: "
                                  "a design file must define `design`, not exit") from None
            except RbsteerError as exc:
                raise DesignError(f"{where}: {_message(exc)}") from None
            except SyntaxError as exc:
                raise DesignError(f"{where}: syntax error at line {exc.lineno}: {_message(exc.msg)}") from None
            except BaseException as exc:  # a user's file may raise anything; report it on one line
                raise DesignError(f"{where} {doing} {_describe(exc)}") from None
            finally:
                state["armed"] = False  # first: from here on the alarm raises nothing
                if state["expired"]:  # even if the file's code caught the first alarm and went on
                    raise _TimeLimit
    except _TimeLimit:
        raise DesignError(f"{where} did not finish loading within {timeout:g} s (--load-timeout)") from None


def load_design(name_or_file: str, timeout: float | None = DEFAULT_LOAD_TIMEOUT, on_stuck=None) -> ControllerKind:
    """A built-in design by name, or the ``design`` defined by a Python file.

    The file must define ``design``: a `Design`, or a function of no arguments
    returning one. It runs as ``python FILE`` would run it (a module beside it
    imports), within ``timeout`` seconds (None: no limit; the limit needs the
    main thread and SIGALRM, and has none elsewhere). ``on_stuck(message)`` is
    called if the file's code goes on `GRACE` s past the limit, catching every
    exception that tells it to stop.

    Raises
    ------
    DesignError
        A missing file, a file that fails to run, raises anything (SystemExit and
        KeyboardInterrupt included: a real Ctrl-C still interrupts), takes longer than
        ``timeout``, defines no design, defines a malformed one, or defines one named
        like a built-in design (up to '-' and '_', as in its C symbols).
    """
    if name_or_file in ALL:
        return builtin(name_or_file)
    if name_or_file in COMPOSITIONS:
        return COMPOSITIONS[name_or_file]()
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise DesignError(f"--load-timeout must be a number of seconds > 0, got {timeout}")
    path = Path(name_or_file)
    try:
        exists, is_file = path.exists(), path.is_file()
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte, a folder that cannot be read
        why = getattr(exc, "strerror", None) or one_line(str(exc))
        raise DesignError(f"design file {one_line(name_or_file, 120)}: {why}") from None
    if path.suffix != ".py" and not exists:
        raise DesignError(f"unknown design {name_or_file!r}: not a built-in ({', '.join(ALL)}), not a "
                          f"composition ({', '.join(COMPOSITIONS)}) and not a design file")
    if not exists:
        raise DesignError(f"design file {name_or_file} does not exist")
    if not is_file:
        raise DesignError(f"design file {name_or_file} is not a file")
    value = _run(path, timeout, on_stuck)
    if value is _MISSING:
        raise DesignError(f"design file {path} defines no `design` (a Design, or a function returning one)")
    if not isinstance(value, ControllerKind):
        raise DesignError(f"design file {path}: `design` is a {type(value).__name__}, not a Design or an Nmpc "
                          "(a controller kind: design.kind.ControllerKind)")
    clash = value.name.replace("_", "-")  # '-' and '_' give the same C symbols (rbs_paper_known)
    if clash in ALL or clash in COMPOSITIONS:
        raise DesignError(f"design file {path}: name {value.name!r} clashes with the built-in design "
                          f"{clash}; give the design another name")
    object.__setattr__(value, "source", name_or_file)  # how the user named it, for headers and hints
    return value


def load_designs(names, timeout: float | None = DEFAULT_LOAD_TIMEOUT, on_stuck=None) -> list[ControllerKind]:
    """Each of ``names`` loaded; every built-in design when ``names`` is empty."""
    return [load_design(n, timeout, on_stuck) for n in (names or list(ALL))]

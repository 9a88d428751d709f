"""How a command ends when it is told to: signals remembered and reported, a closed stdout left quietly."""

from __future__ import annotations

import os
import signal
import sys
import threading

__all__ = ["Signals", "quiet_closed_stdout"]


class Signals:
    """SIGINT and SIGTERM while a command runs: remembered, then raised as KeyboardInterrupt.

    Whatever a library makes of that exception (CasADi turns it into a RuntimeError,
    and rbsteer then into "CVODES failed"; a ``__del__`` swallows it), `main` knows a
    signal came and exits 128 + its number with one line.
    """

    NAMES = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}

    def __enter__(self):
        self.signum = None
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._handle) for s in self.NAMES}
        self.unraisable, sys.unraisablehook = sys.unraisablehook, self._unraisable
        return self

    def _handle(self, signum, frame):
        if self.signum:  # the second: the first was swallowed by code that goes on, so end here
            sys.stderr.write(f"rbsteer: {self.NAMES[signum]}\n")
            sys.stderr.flush()
            os._exit(128 + signum)
        self.signum = signum
        raise KeyboardInterrupt

    def _unraisable(self, info):
        if self.signum and issubclass(info.exc_type, KeyboardInterrupt):
            return  # our own interrupt, raised where Python cannot pass it on (a __del__, a GC callback)
        self.unraisable(info)

    def __exit__(self, *exc):
        for s, handler in self.previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        sys.unraisablehook = self.unraisable
        return False

    def exit(self) -> int:
        signum = self.signum or signal.SIGINT
        try:
            print(f"rbsteer: {self.NAMES[signum]}", file=sys.stderr)
        except OSError:  # no stderr left to tell
            pass
        return 128 + signum


def quiet_closed_stdout() -> int:
    """stdout (or stderr) was closed by the reader (``| head``): end quietly, as SIGPIPE would."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        try:
            os.dup2(devnull, stream.fileno())  # the interpreter's last flush must not fail again
        except (OSError, ValueError, AttributeError):
            pass
    os.close(devnull)
    return 128 + signal.SIGPIPE

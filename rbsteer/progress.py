"""What a long command is doing, how far it is and what is left, on stderr when it is a terminal.

A command opens a progress line over its steps (``with progress.steps(total, "bench"):``);
the code it runs, at any depth, says ``progress.step("latency: verify cold, run 2 of 3")``
as each step begins, a no-op when no command opened one. The line is redrawn in place:
``bench [35% done] latency: verify cold, run 2 of 3; 41 s so far, about 76 s left``; the
estimate is the time per step so far times the steps left (a step may weigh more than one).
Steps opened inside a step (``mintime``'s initial guesses inside ``bench``'s NMPC section)
are that step's parts: its share of the line advances with them.
Nothing is written when stderr is not a terminal (a pipe, a file, a test's capture), so
``--json`` and every captured output stay as they were, nor by a process forked from the command's (a
worker of `design.parallel`: the line is its parent's).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time

__all__ = ["Progress", "steps", "step", "note", "part", "clear", "left_text"]

#: The progress lines open, outermost first (steps are said from deep inside a command).
_OPEN: list = []
#: True in a process forked from the command's (a worker of `design.parallel`): the line is the parent's, and a
#: worker draws nothing, not its parent's line nor one of its own (two processes would redraw one row).
_WORKER = False


def _forked() -> None:
    global _WORKER
    _WORKER = True
    _OPEN.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forked)


def left_text(seconds: float) -> str:
    """``about 40 s left``, ``about 3 min left``."""
    if not math.isfinite(seconds):
        return "time left not known yet"
    return f"about {seconds:.0f} s left" if seconds < 90 else f"about {seconds / 60:.0f} min left"


class Progress:
    """A progress line over ``total`` steps (of weight 1 unless said) on ``stream`` (stderr), drawn only when
    ``tty`` (default: whether the stream is a terminal). With a ``parent``, the steps are the parts of the
    parent's step under way, drawn on its line."""

    def __init__(self, total: float, what: str, stream=None, tty: bool | None = None, clock=time.monotonic,
                 parent: Progress | None = None):
        self.stream = stream if stream is not None else sys.stderr
        try:
            self.tty = self.stream.isatty() if tty is None else tty
        except (AttributeError, ValueError):
            self.tty = False
        self.total, self.what, self.clock, self.parent = max(total, 1e-9), what, clock, parent
        self.done, self.t0, self.label, self._weight, self._width = 0.0, clock(), "", 0.0, 0

    def step(self, label: str, weight: float = 1.0) -> None:
        """Step ``label`` begins (the one before, of its weight, is done)."""
        self.done += self._weight
        self._weight, self.label = weight, label
        self.note(label)

    def note(self, label: str, fraction: float = 0.0) -> None:
        """The step under way is at ``label``, ``fraction`` of it done (drawn again, without advancing)."""
        if self.parent is not None:
            self.parent.note(f"{self.parent.label}: {label}", (self.done + fraction * self._weight) / self.total)
        else:
            self._draw(fraction * self._weight, label)

    def _draw(self, extra: float, label: str) -> None:
        if not self.tty or _WORKER:
            return
        done, elapsed = self.done + extra, self.clock() - self.t0
        left = elapsed / done * max(self.total - done, 0.0) if done > 0 else math.nan
        line = (f"{self.what} [{100 * min(done / self.total, 1.0):.0f}% done] {label}; "
                f"{elapsed:.0f} s so far, {left_text(left)}")
        try:  # one row: a line that wraps cannot be redrawn in place
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = 0
        if columns > 20 and len(line) >= columns:
            line = line[:columns - 2] + "…"
        self.stream.write("\r" + line.ljust(self._width))
        self.stream.flush()
        self._width = len(line)

    def close(self) -> None:
        """Clear the line (the command's own output follows; the next step draws it again)."""
        if self.tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0


@contextlib.contextmanager
def steps(total: float, what: str, stream=None, tty: bool | None = None):
    """A progress line for the ``with`` block (`step` draws on it); inside another, the parts of its step."""
    p = Progress(total, what, stream, tty, parent=_OPEN[-1] if _OPEN else None)
    _OPEN.append(p)
    try:
        yield p
    finally:
        _OPEN.remove(p)
        if p.parent is None:
            p.close()


def step(label: str, weight: float = 1.0) -> None:
    """Step ``label`` of the innermost progress line begins; nothing when no command opened one."""
    if _OPEN:
        _OPEN[-1].step(label, weight)


def note(label: str) -> None:
    """The step under way is at ``label``; nothing when no command opened a progress line."""
    if _OPEN:
        _OPEN[-1].note(label)


def part(fraction: float, label: str) -> None:
    """``fraction`` of the step under way is done, and it is at ``label`` (a sweep's runs, as they come)."""
    if _OPEN:
        _OPEN[-1].note(f"{_OPEN[-1].label}: {label}", fraction)


def clear() -> None:
    """Take the progress line off the terminal, so that a line of the command's output starts clean."""
    if _OPEN:
        _OPEN[0].close()

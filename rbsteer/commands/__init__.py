"""Each `rbsteer` command's work, as a function of plain arguments that returns a `Report`.

`rbsteer.cli` builds the parser and calls ``run(**options)`` of the command's module
here; a test calls the same function without a process. A command emits its lines as it
goes (``emit``, print by default: long runs show their progress) and returns the exit
status with the values it computed. A user error raises `design.errors.RbsteerError`,
which the command line prints as one line with exit status 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Report", "DEFAULT_DT", "DEFAULT_OUT", "load", "load_one", "say"]

#: --dt's default for the closed-form designs (an NMPC design runs at its own sample period)
DEFAULT_DT = 1e-3
#: Where the committed C of the built-in designs lives.
DEFAULT_OUT = "generated_c"


@dataclass
class Report:
    """What a command did: its exit status (0 ok, 1 a check failed) and the values behind its output."""

    code: int = 0
    values: dict = field(default_factory=dict)


def say(text: str) -> None:
    """A command's default ``emit``: a line on stdout, flushed (a pipe sees each report as it is done), the
    progress line on a terminal (`rbsteer.progress`) taken off first."""
    from rbsteer import progress

    progress.clear()
    print(text, flush=True)


def load(names, load_timeout=None, on_stuck=None) -> list:
    """The designs ``names`` (built-in names or design files; every built-in when empty)."""
    from design.loader import DEFAULT_LOAD_TIMEOUT, load_designs

    return load_designs(names, DEFAULT_LOAD_TIMEOUT if load_timeout is None else load_timeout, on_stuck=on_stuck)


def load_one(name, load_timeout=None, on_stuck=None):
    """One design, by built-in name or design file."""
    return load([name], load_timeout, on_stuck)[0]

"""The command line's part of each controller kind: how simulate, robustness, sweep and bench run it.

`part(design)` finds the part registered for the design's kind (`design.kind.KindRegistry`);
the commands (`rbsteer.commands`) call only what `KindRuns` lists.
"""

from . import closed_form, composition, estimator, nmpc  # noqa: F401  (the built-in kinds register themselves)
from .registry import RUNS, KindRuns, find, part

__all__ = ["KindRuns", "RUNS", "part", "find"]

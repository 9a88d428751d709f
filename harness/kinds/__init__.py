"""The harness's part of each controller kind: how its C is checked against Python, on the host and on a target.

`part(design)` finds the part registered for the design's kind (`design.kind.KindRegistry`).
`refusal` says, in one line, why a design is not checked in a precision or on a target
(the kind's own reason), so a command over every built-in skips it by name.
"""

from . import closed_form, composition, estimator, nmpc  # noqa: F401  (the built-in kinds register themselves)
from .registry import HARNESS, KindHarness, fuzz_target, part, refusal, run, run_on_target, target_reals

__all__ = ["KindHarness", "HARNESS", "part", "refusal", "run", "run_on_target", "target_reals", "fuzz_target"]

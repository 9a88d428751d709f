"""The harness's part of each controller kind: how its C is checked against Python, on the host and on a target.

`part(design)` finds the part registered for the design's kind (`design.kind.KindRegistry`).
`refusal` says, in one line, why a design is not checked in a precision or on a target
(the kind's own reason), so a command over every built-in skips it by name.
"""

from __future__ import annotations

from typing import Protocol

from design.kind import KindRegistry
from design.nmpc import Nmpc
from design.spec import Design

from .nmpc import run_nmpc_harness
from .nmpc_target import run_nmpc_target, target_refusal
from .run import HarnessResult, run_harness
from .target import run_target_harness

__all__ = ["KindHarness", "HARNESS", "part", "refusal", "run", "run_on_target"]


class KindHarness(Protocol):
    """What the harness asks of a kind."""

    def run(self, design, real: str, method: str, sanitize: bool) -> HarnessResult:
        """Its C built in ``real`` on the host and checked (vectors, closed loop, API)."""

    def run_on_target(self, design, target: str, method: str) -> HarnessResult:
        """Its C cross-compiled for ``target`` and checked on QEMU."""

    def target_refusal(self, design, target: str) -> str | None:
        """None when the design fits ``target``, else why not, in one line."""


HARNESS = KindRegistry("C harness")


def part(design) -> KindHarness:
    return HARNESS.part(design)


@HARNESS.register(Design)
class ClosedFormHarness:
    def run(self, design, real, method, sanitize):
        return run_harness(design, real, method, sanitize=sanitize)

    def run_on_target(self, design, target, method):
        return run_target_harness(design, target, method=method)

    def target_refusal(self, design, target):
        return None


@HARNESS.register(Nmpc)
class NmpcHarness:
    def run(self, design, real, method, sanitize):
        return run_nmpc_harness(design, real, sanitize=sanitize)  # RK4 shooting whatever ``method``

    def run_on_target(self, design, target, method):
        return run_nmpc_target(design, target)

    def target_refusal(self, design, target):
        return target_refusal(design, target)


def refusal(design, real: str | None = None, target: str | None = None) -> str | None:
    """Why ``design`` is not checked in ``real`` (None: any) or on ``target`` (None: the host), or None."""
    return ((real and design.precision_refusal(real))
            or (target and part(design).target_refusal(design, target)) or None)


def run(design, real: str = "double", method: str = "rk4", sanitize: bool = False) -> HarnessResult:
    """The host harness of ``design``'s kind."""
    return part(design).run(design, real, method, sanitize)


def run_on_target(design, target: str, method: str = "rk4") -> HarnessResult:
    """The on-target harness of ``design``'s kind."""
    return part(design).run_on_target(design, target, method)

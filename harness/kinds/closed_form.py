"""The harness's part of a closed-form law: harness.c against the lowering (harness/run.py, harness/target.py)."""

from __future__ import annotations

from design.spec import Design

from ..run import run_harness
from ..target import run_target_harness
from .registry import HARNESS

__all__ = ["ClosedFormHarness"]


@HARNESS.register(Design)
class ClosedFormHarness:
    target_real = "float"  # the single-precision FPU's build

    def run(self, design, real, method, sanitize):
        return run_harness(design, real, method, sanitize=sanitize)

    def run_on_target(self, design, target, method):
        return run_target_harness(design, target, method=method)

    def target_refusal(self, design, target):
        return None

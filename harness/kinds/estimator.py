"""The harness's part of an estimator: estimator_harness.c against the reference filter (harness/estimator.py)."""

from __future__ import annotations

from design.errors import RbsteerError
from design.estimator import Ekf

from ..estimator import run_estimator_harness
from ..fuzz_target import FuzzTarget
from .registry import HARNESS

__all__ = ["EstimatorHarness", "NOT_YET"]

#: Why an estimator is not run on a target yet (its host harness, in double and float, and its fuzz target are).
NOT_YET = "an estimator has a host harness and a fuzz target only so far: no on-target harness yet"


@HARNESS.register(Ekf)
class EstimatorHarness:
    def target_reals(self, design):
        return ("float",)

    def run(self, design, real, method, sanitize, generated=None):
        return run_estimator_harness(design, real, sanitize=sanitize, generated=generated)  # RK4 whatever method

    def run_on_target(self, design, target, method, real):
        raise RbsteerError(NOT_YET)

    def target_refusal(self, design, target):
        return NOT_YET

    def fuzz_refusal(self, design):
        return None

    def fuzz(self, design):
        return FuzzTarget("fuzz_estimator.c", design.sample)  # its outputs are estimates: no bound to check

    def reference(self, design):
        raise RbsteerError(f"{design.name} estimates; a composition's controller steers (design.composition)")

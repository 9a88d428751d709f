"""The harness's part of a closed-form law: harness.c against the lowering (harness/run.py, harness/target.py)."""

from __future__ import annotations

from design.spec import Design

from ..fuzz_target import FuzzTarget
from ..run import run_harness
from ..target import run_target_harness
from .registry import HARNESS

__all__ = ["ClosedFormHarness", "FUZZ_DT"]

#: The fuzzed dt's usual value: rbsteer's default sample period of a closed-form law (1 ms).
FUZZ_DT = 1e-3


@HARNESS.register(Design)
class ClosedFormHarness:
    def target_reals(self, design):
        return ("float",)  # the single-precision FPU's build

    def run(self, design, real, method, sanitize, generated=None):
        return run_harness(design, real, method, sanitize=sanitize, generated=generated)

    def run_on_target(self, design, target, method, real):
        return run_target_harness(design, target, method=method)

    def target_refusal(self, design, target):
        return None

    def fuzz_refusal(self, design):
        return None

    def fuzz(self, design):
        return FuzzTarget("fuzz_closed_form.c", FUZZ_DT)  # the header states no torque bound

    def reference(self, design):
        import numpy as np

        from codegen.lowering import lower

        step = lower(design).step

        class Law:
            def init(self):
                return np.asarray(design.xi0, float)

            def step(self, xi, x, p, dt):
                tau, xi_next = step(x, xi, p, dt)
                return np.asarray(tau.full()).ravel(), np.asarray(xi_next.full()).ravel()

        return Law()

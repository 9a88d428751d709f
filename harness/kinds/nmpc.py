"""The harness's part of an NMPC design: nmpc_harness.c against the real-time iteration (harness/nmpc*.py)."""

from __future__ import annotations

from design.nmpc import Nmpc

from ..fuzz_target import FuzzTarget
from ..nmpc import run_nmpc_harness
from ..nmpc_target import run_nmpc_target, target_refusal
from .registry import HARNESS

__all__ = ["NmpcHarness"]


@HARNESS.register(Nmpc)
class NmpcHarness:
    #: its float closed loop is reported, not asserted (harness/nmpc.py's TOLERANCES): a float plan parts from the
    #: double one by more than rounding (nmpc-detumble-m4f: 2.3e-2 rad/s at the end of the braking)
    float_loop_follows = False

    def target_reals(self, design):
        return tuple(design.precisions)  # each precision it is validated in (nmpc-detumble-m4f: double, float)

    def run(self, design, real, method, sanitize, generated=None):
        return run_nmpc_harness(design, real, sanitize=sanitize, generated=generated)  # RK4 whatever ``method``

    def run_on_target(self, design, target, method, real):
        return run_nmpc_target(design, target, real=real)

    def target_refusal(self, design, target):
        return target_refusal(design, target)

    def fuzz_refusal(self, design):
        return None

    def fuzz(self, design):
        return FuzzTarget("fuzz_nmpc.c", design.sample, tau_bound="tau_max")  # |tau_i| <= tau_max, its header

    def reference(self, design):
        import numpy as np

        from design.rti import NmpcReference, lower_nmpc

        ref = NmpcReference(lower_nmpc(design))

        class Planner:
            def init(self):
                return ref.init()

            def step(self, state, x, p, dt):
                tau, state, _ = ref.step(state, x, p, dt)
                return np.asarray(tau, float).ravel(), state

        return Planner()

"""The harness's part of a composition: its loop in C (harness/composed.c: its glue and both parts' generated C)
against the Python composition (`harness.composed_reference`), in closed loop.

The check (`CHECKS`): from a few starts on bodies the model gets wrong, with gyro noise, the clip and the lag of
the flight world, the true state and every estimator output at the end of a short run, C against Python:
to 1e-12 in double (the same operations: measured 0), and within `FLOAT_TOL` in float (the loop's own rounding:
measured 1.1e-6 rad/s and 1.8e-5 of each estimate after 2 s on ekf-fast-steering). A composition runs on the
host only: its parts have their own on-target harnesses and fuzz targets.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from design.composition import Composition
from design.errors import RbsteerError

from ..composed_runs import build_composed_runner
from ..run import HarnessResult, ModeResult
from .registry import HARNESS

__all__ = ["CompositionHarness", "CHECKS", "FLOAT_TOL", "HOST_ONLY"]

#: (true body, x(0), noise seed) of each checked run.
CHECKS = (((950.0, 780.0, 620.0), (0.5, -0.3, 0.4), 11), ((860.0, 830.0, 570.0), (-0.2, 0.4, -0.3), 12))
#: |C - Python| allowed: (the true state, rad/s; each estimate, relative), by precision.
FLOAT_TOL = {"double": (1e-12, 1e-12), "float": (1e-4, 1e-3)}
HOST_ONLY = "a composition runs on the host only: its parts have their own on-target harnesses and fuzz targets"


def _t_final(c) -> float:
    """A short run that still has the controller step more than once: 15 samples of a planner, 0.4 s of a law."""
    return 15 * c.controller_sample if c.every > 1 else 0.4


@HARNESS.register(Composition)
class CompositionHarness:
    def target_reals(self, design):
        return ("double",)

    def run(self, design, real, method, sanitize, generated=None):
        from ..composed_reference import simulate_composed
        from . import part

        c = design
        t_final = _t_final(c)
        n = int(round(t_final / c.gyro_dt))
        tol_x, tol_e = FLOAT_TOL[real]
        # a controller whose own harness reports its float closed loop rather than asserting it (its float plans part
        # from the double ones: `KindHarness.float_loop_follows`) has the composed loop's reported too, the contract
        # (codes, finite commands, the re-plans' count) asserted
        follows = real == "double" or getattr(part(c.controller), "float_loop_follows", True)
        controller = part(c.controller).reference(c.controller)
        with tempfile.TemporaryDirectory() as tmp:
            runner = build_composed_runner(c, Path(tmp), real=real, sanitize=sanitize)
            got = runner.batch(c.controller_defaults(50.0), list(CHECKS), n, delay=1, clip=50.0, sigma=1e-3)
        lines, passed, failed = [], 0, 0
        nq = len(c.estimator.estimated_names) + c.plant.nx
        for (body, x0, seed), g in zip(CHECKS, got):
            ref = simulate_composed(c, controller, x0=x0, t_final=t_final, body=body, tau_max=50.0, noise=1e-3,
                                    seed=seed, delay=1)
            dx = float(np.max(np.abs(np.array(g.x_end) - ref.x[-1])))
            want = ref.estimates[-1][:nq]
            de = float(np.max(np.abs(np.array(g.out_end[:nq]) - want) / np.maximum(np.abs(want), 1e-300)))
            same = (g.replans, g.refused) == (ref.replans, ref.refused)
            close = (dx <= tol_x and de <= tol_e and same) if follows else bool(np.all(np.isfinite(g.x_end)))
            ok = close and not (g.non_ok_estimator or g.non_ok_controller or g.non_finite)
            passed, failed = passed + ok, failed + (not ok)
            tols = (f"(tol {tol_x:g})", f"(tol {tol_e:g})") if follows else ("(reported)", "(reported)")
            lines.append(f"{'ok' if ok else 'FAIL'} body {body} x0 {x0}: |x - Python| {dx:.3g} rad/s {tols[0]}, "
                         f"estimates {de:.3g} of their values {tols[1]}, re-plans {g.replans}/{ref.replans}, "
                         f"refused {g.refused}/{ref.refused}, codes but OK {g.non_ok_estimator + g.non_ok_controller}")
        if not follows:
            lines.append(f"the float loop is reported, not asserted: {c.controller.name}'s float plans part from the "
                         "double ones, as its own harness reports; asserted: every code OK, every command finite")
        lines.append(f"{passed} passed, {failed} failed")
        return HarnessResult(c.name, real, [ModeResult("closed-loop", passed, failed, "\n".join(lines), 0)])

    def run_on_target(self, design, target, method, real):
        raise RbsteerError(HOST_ONLY)

    def target_refusal(self, design, target):
        return HOST_ONLY

    def fuzz_refusal(self, design):
        return HOST_ONLY

    def fuzz(self, design):
        raise RbsteerError(HOST_ONLY)

    def reference(self, design):
        raise RbsteerError(f"{design.name} is a composition, not a part of one: its loop is "
                           "harness.composed_reference.simulate_composed")

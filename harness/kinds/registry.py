"""The harness layer's registry of kinds and what it asks of one (re-exported by harness.kinds)."""

from __future__ import annotations

from typing import Protocol

from design.kind import KindRegistry

from ..fuzz_target import FuzzTarget
from ..run import HarnessResult

__all__ = ["KindHarness", "HARNESS", "part", "refusal", "run", "run_on_target", "target_reals", "fuzz_target"]


class KindHarness(Protocol):
    """What the harness asks of a kind. A kind may say ``float_loop_follows = False``: its float closed loop is
    reported against the double reference, not asserted (a composition with it as controller does the same)."""

    def target_reals(self, design) -> tuple:
        """The precisions its on-target harness builds ``design`` in, in order."""

    def run(self, design, real: str, method: str, sanitize: bool, generated=None) -> HarnessResult:
        """Its C built in ``real`` on the host and checked (vectors, closed loop, API). ``generated``: a folder
        holding the design's C as `codegen.generate.generate` writes it now (`rbsteer build`'s, just generated or
        checked unchanged), read only; None generates it afresh."""

    def run_on_target(self, design, target: str, method: str, real: str) -> HarnessResult:
        """Its C cross-compiled for ``target`` in ``real`` (one of `target_reals`) and checked on QEMU."""

    def target_refusal(self, design, target: str) -> str | None:
        """None when the design fits ``target``, else why not, in one line."""

    def fuzz(self, design) -> FuzzTarget:
        """Its libFuzzer program (harness/fuzz_<kind>.c) and what the oracle needs of ``design``."""

    def fuzz_refusal(self, design) -> str | None:
        """None when it has a fuzz target, else why not, in one line."""

    def reference(self, design):
        """Its sample in Python, the C's operations through CasADi: an object with ``init()`` (a cold state) and
        ``step(state, x, p, dt) -> (tau, next state)``; what a composition's loop and the campaigns compare the C
        with. A kind that steers nothing raises `design.errors.RbsteerError`, saying why."""


HARNESS = KindRegistry("C harness")


def part(design) -> KindHarness:
    return HARNESS.part(design)


def refusal(design, real: str | None = None, target: str | None = None, fuzz: bool = False) -> str | None:
    """Why ``design`` is not checked in ``real`` (None: any), on ``target`` (None: the host) or, with ``fuzz``,
    fuzzed, or None."""
    why = ((real and design.precision_refusal(real)) or (target and part(design).target_refusal(design, target))
           or (fuzz and part(design).fuzz_refusal(design)))
    if not why and target and real and real not in target_reals(design):
        why = (f"--target runs {design.name}'s {' and '.join(target_reals(design))} build only (its on-target "
               f"harness compares that build with Python and the host), not --real {real}")
    return why or None


def run(design, real: str = "double", method: str = "rk4", sanitize: bool = False,
        generated=None) -> HarnessResult:
    """The host harness of ``design``'s kind (``generated``: see `KindHarness.run`)."""
    return part(design).run(design, real, method, sanitize, generated)


def target_reals(design) -> tuple:
    """The precisions ``design``'s on-target harness builds, in order."""
    return tuple(part(design).target_reals(design))


def run_on_target(design, target: str, method: str = "rk4", real: str | None = None) -> HarnessResult:
    """The on-target harness of ``design``'s kind, in ``real`` (None: the first of `target_reals`)."""
    return part(design).run_on_target(design, target, method, real or target_reals(design)[0])


def fuzz_target(design) -> FuzzTarget:
    """The fuzz target of ``design``'s kind (harness/fuzz.py builds and runs it)."""
    return part(design).fuzz(design)

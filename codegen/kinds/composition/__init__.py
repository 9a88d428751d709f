"""A composition (`design.composition.Composition`): the glue between its estimator's C and its controller's C.

Its parts are generated as themselves (their own files, contract and claims); the composition adds
one header and one source: the call sequence (which step to call when, and what passes between
them), the map from the estimator's outputs to the controller's run-time vector (CasADi's C of
`Composition.map_function`) and the re-plan rule (`Composition.replans`). `codegen.generate`
writes a composition's parts with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from design.composition import Composition

from ...lowering import c_prefix
from ...render import DESIGN_HEADER, DESIGN_SOURCE
from ..registry import CODEGEN
from .context import composition_context

__all__ = ["CompositionCodegen", "LoweredComposition", "lower_composition"]


@dataclass(frozen=True)
class LoweredComposition:
    design: Composition
    prefix: str
    map: ca.Function  # (out, p) -> p_next: `Composition.map_function`

    @property
    def functions(self) -> tuple:
        return (self.map,)


def lower_composition(c: Composition, prefix: str | None = None) -> LoweredComposition:
    prefix = prefix or c_prefix(c)
    return LoweredComposition(c, prefix, c.map_function(f"{prefix}_casadi_map"))


@CODEGEN.register(Composition)
class CompositionCodegen:
    templates = (("composition.h.j2", DESIGN_HEADER), ("composition.c.j2", DESIGN_SOURCE))

    def lower(self, design, method: str):
        return lower_composition(design)

    def context(self, low) -> dict:
        return composition_context(low)

    def casadi_functions(self, low) -> tuple:
        return low.functions

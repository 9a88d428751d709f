"""A closed-form law (`design.spec.Design`): lowered by `codegen.lowering`, laid out by its templates/."""

from __future__ import annotations

from design.spec import Design

from ...increment import step_increment
from ...lowering import lower
from ...render import DESIGN_HEADER, DESIGN_SOURCE
from ..registry import CODEGEN
from .context import design_context

__all__ = ["ClosedFormCodegen"]


@CODEGEN.register(Design)
class ClosedFormCodegen:
    templates = (("design.h.j2", DESIGN_HEADER), ("design.c.j2", DESIGN_SOURCE))

    def lower(self, design, method: str):
        return lower(design, method)

    def context(self, low) -> dict:
        return design_context(low)

    def casadi_functions(self, low) -> tuple:
        # the API's step commits the increment itself
        return (*low.functions, step_increment(low))

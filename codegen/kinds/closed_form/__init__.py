"""A closed-form law (`design.spec.Design`): lowered by `codegen.lowering`, laid out by design.c.j2/design.h.j2."""

from __future__ import annotations

from design.spec import Design

from ...context import design_context
from ...increment import step_increment
from ...lowering import lower
from ..registry import CODEGEN

__all__ = ["ClosedFormCodegen"]


@CODEGEN.register(Design)
class ClosedFormCodegen:
    templates: dict = {}  # the manifest's own templates

    def lower(self, design, method: str):
        return lower(design, method)

    def context(self, low) -> dict:
        return design_context(low)

    def casadi_functions(self, low) -> tuple:
        # the API's step commits the increment itself
        return (*low.functions, step_increment(low))

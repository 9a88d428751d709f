"""A real-time-iteration NMPC (`design.nmpc.Nmpc`): lowered by `design.rti`, laid out by its templates/."""

from __future__ import annotations

from design.nmpc import Nmpc
from design.rti import lower_nmpc

from ...lowering import c_prefix
from ...render import DESIGN_HEADER, DESIGN_SOURCE
from ..registry import CODEGEN
from .context import nmpc_context

__all__ = ["NmpcCodegen"]


@CODEGEN.register(Nmpc)
class NmpcCodegen:
    templates = (("nmpc.h.j2", DESIGN_HEADER), ("nmpc.c.j2", DESIGN_SOURCE))

    def lower(self, design, method: str):
        return lower_nmpc(design, c_prefix(design))  # the shooting map is RK4 whatever ``method``

    def context(self, low) -> dict:
        return nmpc_context(low)

    def casadi_functions(self, low) -> tuple:
        return tuple(low.functions)

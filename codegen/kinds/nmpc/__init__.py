"""A real-time-iteration NMPC (`design.nmpc.Nmpc`): lowered by `design.rti`, laid out by nmpc.c.j2/nmpc.h.j2."""

from __future__ import annotations

from design.nmpc import Nmpc
from design.rti import lower_nmpc

from ...lowering import c_prefix
from ...nmpc_context import nmpc_context
from ..registry import CODEGEN

__all__ = ["NmpcCodegen"]


@CODEGEN.register(Nmpc)
class NmpcCodegen:
    templates = {"design.h.j2": "nmpc.h.j2", "design.c.j2": "nmpc.c.j2"}

    def lower(self, design, method: str):
        return lower_nmpc(design, c_prefix(design))  # the shooting map is RK4 whatever ``method``

    def context(self, low) -> dict:
        return nmpc_context(low)

    def casadi_functions(self, low) -> tuple:
        return tuple(low.functions)

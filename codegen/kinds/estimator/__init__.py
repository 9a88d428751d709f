"""An estimator (`design.estimator.Ekf`): lowered by `design.ekf`, laid out by its templates/."""

from __future__ import annotations

from design.ekf import lower_ekf
from design.estimator import Ekf

from ...lowering import c_prefix
from ...render import DESIGN_HEADER, DESIGN_SOURCE
from ..registry import CODEGEN
from .context import estimator_context

__all__ = ["EstimatorCodegen"]


@CODEGEN.register(Ekf)
class EstimatorCodegen:
    templates = (("estimator.h.j2", DESIGN_HEADER), ("estimator.c.j2", DESIGN_SOURCE))

    def lower(self, design, method: str):
        return lower_ekf(design, c_prefix(design))  # the model's RK4 whatever ``method``

    def context(self, low) -> dict:
        return estimator_context(low)

    def casadi_functions(self, low) -> tuple:
        return tuple(low.functions)

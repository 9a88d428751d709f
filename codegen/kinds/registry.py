"""The codegen layer's registry of kinds and what it asks of one (re-exported by codegen.kinds)."""

from __future__ import annotations

from typing import Protocol

from design.kind import KindRegistry

__all__ = ["KindCodegen", "CODEGEN", "part"]


class KindCodegen(Protocol):
    """What `codegen.generate` asks of a kind."""

    #: Its per-design files: (template, output with {prefix}), the templates in its folder's templates/.
    templates: tuple

    def lower(self, design, method: str):
        """The design lowered to CasADi Functions (a value with ``prefix``, ``design`` and ``functions``)."""

    def context(self, low) -> dict:
        """The per-design templates' values (decides the design's requirements first)."""

    def casadi_functions(self, low) -> tuple:
        """The CasADi Functions its C is generated from, in the order CasADi's code generator gets them."""


CODEGEN = KindRegistry("code generator")


def part(design) -> KindCodegen:
    """The code generator's part of ``design``'s kind."""
    return CODEGEN.part(design)

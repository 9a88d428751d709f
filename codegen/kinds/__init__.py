"""The code generator's part of each controller kind: lowering, the templates' context, the templates.

`part(design)` finds the part registered for the design's kind (`design.kind.KindRegistry`);
`codegen.generate` calls only what `KindCodegen` lists, so a new kind plugs in as one
folder here with one registered class, and no branch anywhere else.
"""

from . import closed_form, composition, estimator, nmpc  # noqa: F401  (the built-in kinds register themselves)
from .registry import CODEGEN, KindCodegen, part

__all__ = ["KindCodegen", "CODEGEN", "part"]

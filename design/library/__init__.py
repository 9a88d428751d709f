"""The built-in designs, by name."""

from . import adaptive_steering, fast_steering, paper_adaptive, paper_adaptive_robust, paper_known, smooth_steering

__all__ = ["BUILTIN", "builtin"]

#: name -> factory ``make(plant=None)``
BUILTIN = {
    "paper-known": paper_known.make,
    "paper-adaptive": paper_adaptive.make,
    "smooth-steering": smooth_steering.make,
    "fast-steering": fast_steering.make,
    "paper-adaptive-robust": paper_adaptive_robust.make,
    "adaptive-steering": adaptive_steering.make,
}


def builtin(name: str, plant=None):
    """Build the built-in design ``name`` (see `BUILTIN`)."""
    return BUILTIN[name](plant)

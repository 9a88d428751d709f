"""Compiler flags for generated C: one definition, used by the generated build files and the harness.

Every generated file compiles clean with these and no per-file flag (codegen.casadi_c
types CasADi's literals and casts its unused parameters to void).
"""

from __future__ import annotations

from .targets import CROSS

__all__ = ["STD_FLAGS", "WARN_FLAGS", "STRICT_FLAGS", "REALS", "ARM_TARGETS"]

STD_FLAGS = ("-std=c99",)
WARN_FLAGS = ("-Wall", "-Wextra", "-Wpedantic")
#: What a firmware team's build adds; the generated C is clean under all of them, double and float.
STRICT_FLAGS = ("-Wdouble-promotion", "-Wconversion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes")
REALS = ("double", "float")
#: Cortex targets: CPU and FPU flags, read from the one table of targets (codegen.targets).
ARM_TARGETS = {t.name: t.flags for t in CROSS}

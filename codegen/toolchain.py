"""Compiler flags for generated C: one definition, used by the generated Makefile and the harness."""

from __future__ import annotations

__all__ = ["STD_FLAGS", "WARN_FLAGS", "CASADI_FLAGS", "CASADI_FLOAT_FLAGS", "REALS"]

STD_FLAGS = ("-std=c99",)
WARN_FLAGS = ("-Wall", "-Wextra", "-Wpedantic")
#: CasADi's generated functions take work arrays and a memory index that these SX
#: functions never use.
CASADI_FLAGS = ("-Wno-unused-parameter",)
#: CasADi prints doubling and reciprocal as (2.*a) and (1./a): in the float build this
#: makes such literals float, so no operation is promoted to double (2 and 1 are exact).
CASADI_FLOAT_FLAGS = ("-fsingle-precision-constant",)
REALS = ("double", "float")

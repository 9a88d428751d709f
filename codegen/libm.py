"""Which C library maths functions a lowered CasADi Function's generated C calls, and which of them round freely.

CasADi's C emits each operation of the SX graph as C arithmetic or as a call
(``pow``, ``tanh``, ...; ``powf``, ``tanhf`` in the float build, through
``RBSTEER_MATH``). IEEE 754 requires + - * / and ``sqrt`` to be correctly
rounded, and ``fabs``, ``fmin``, ``fmax``, ``floor``, ``ceil``, ``copysign``,
``fmod`` are exact, so two conforming C libraries agree on them bit for bit. The
others (`UNROUNDED`) are only as good as the library: glibc's and newlib's
``powf`` may differ in the last bit, and the generated C after them carries
the difference on. The list is read from the design's own expressions (the
Function's instructions), not from the C text.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["UNROUNDED", "library_calls"]

#: CasADi operation -> the C function it becomes, for the functions no standard requires correctly rounded.
UNROUNDED = {
    getattr(ca, f"OP_{op}"): name
    for op, name in (
        ("POW", "pow"), ("CONSTPOW", "pow"), ("EXP", "exp"), ("LOG", "log"), ("SIN", "sin"), ("COS", "cos"),
        ("TAN", "tan"), ("ASIN", "asin"), ("ACOS", "acos"), ("ATAN", "atan"), ("ATAN2", "atan2"),
        ("SINH", "sinh"), ("COSH", "cosh"), ("TANH", "tanh"), ("ASINH", "asinh"), ("ACOSH", "acosh"),
        ("ATANH", "atanh"), ("ERF", "erf"), ("ERFINV", "erfinv"), ("HYPOT", "hypot"), ("LOG1P", "log1p"),
        ("EXPM1", "expm1"),
    )
}


def library_calls(fn: ca.Function) -> frozenset:
    """The C maths functions of `UNROUNDED` that ``fn``'s generated C calls (double names: ``pow``, ``tanh``).

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> sorted(library_calls(ca.Function("f", [x], [ca.tanh(x) * x**1.5 + ca.sqrt(x) * x])))  # sqrt: rounded
    ['pow', 'tanh']
    """
    return frozenset(UNROUNDED[op] for op in (fn.instruction_id(k) for k in range(fn.n_instructions()))
                     if op in UNROUNDED)

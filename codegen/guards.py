"""The parameter conditions a design's proof needs, as run-time checks: one value, rendered for C and Python.

A requirement that holds only under a condition (``holds-if``; smooth-steering's
V-dot identity needs J12 != 0) is proved nowhere else. Each condition ``c != 0`` is
restated in the run-time parameters (definitions substituted, the numerator
factored: J12 = (j1 - j2)/j3 gives j1 - j2) and each factor of the form ``p``,
``p - q`` or ``p + q`` becomes a `Guard`. The generated C refuses parameters that
break a guard (``RBSTEER_ERR_PARAM``, as for the plant's rules) and the harness
expects exactly that, from the same `Guard` values. ``a != b`` is decided exactly in
any IEEE precision, so C and Python agree in the float build too. A factor of
another form is not checked at run time; `requirement_guards` lists it apart so
the header can say so.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from design.checks.lyapunov import identity
from design.symbolic import closed_loop

__all__ = ["Guard", "requirement_guards", "guards_hold"]


@dataclass(frozen=True)
class Guard:
    """``name != sign * other`` (``other`` empty: ``name != 0``); ``source`` is the proof's condition."""

    name: str
    other: str = ""
    sign: int = 1
    source: str = ""

    def text(self) -> str:
        rhs = "0" if not self.other else (self.other if self.sign > 0 else f"-{self.other}")
        return f"{self.name} != {rhs}"

    def holds(self, values) -> bool:
        a = float(values[self.name])
        b = self.sign * float(values[self.other]) if self.other else 0.0
        return bool(a != b)

    def c_condition(self, index, var: str = "v") -> str:
        rhs = "(rbsteer_real)0" if not self.other else f"{'' if self.sign > 0 else '-'}{var}[{index[self.other]}]"
        return f"{var}[{index[self.name]}] != {rhs}"


def _factor_guard(f, names, source):
    """A Guard for a factor p, p - q or p + q of parameters (unit coefficients), else None."""
    if f.is_Symbol and str(f) in names:
        return Guard(str(f), source=source)
    terms = sp.Add.make_args(sp.expand(f))
    if len(terms) != 2:
        return None
    parts = [t.as_coeff_Mul() for t in terms]
    if not all(abs(c) == 1 and m.is_Symbol and str(m) in names for c, m in parts):
        return None
    (c1, m1), (c2, m2) = sorted(parts, key=lambda cm: (-cm[0], str(cm[1])))
    return Guard(str(m1), str(m2), -int(c1 * c2), source)


@cache
def requirement_guards(design) -> tuple[tuple, tuple]:
    """(guards, unchecked): the requirement's conditions as Guards, and the factors that are not."""
    names = set(design.vector_names)
    defs = design.plant.sympy_params()[1]
    guards, unchecked = [], []
    for cond in identity(closed_loop(design)).conditions:
        source = f"{sp.sstr(cond)} != 0"
        num = sp.fraction(sp.together(sp.sympify(cond).xreplace(defs)))[0]
        for f, _ in sp.factor_list(num)[1]:
            g = _factor_guard(f, names, source)
            if g is None:
                unchecked.append(f"{sp.sstr(f)} != 0 (from {source})")
            elif g not in guards:
                guards.append(g)
    return tuple(guards), tuple(unchecked)


def guards_hold(design, values) -> bool:
    """Every guard of the design's requirement on the run-time parameter vector ``values``."""
    mapping = dict(zip(design.vector_names, values))
    return all(g.holds(mapping) for g in requirement_guards(design)[0])

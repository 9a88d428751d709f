"""Parameter validity rules as data: one rule, rendered for Python, for C and for people.

A rule compares two sums of parameters, ``sum(lhs) op scale * sum(rhs) + const``
with ``op`` one of ``>``, ``>=``, ``<`` and ``<=`` (an empty side is 0; ``scale``
and ``const`` are numbers of the design, 1 and 0 unless said: a gain's bound by a
design constant, ``t_guess <= 100``, or by another gain, ``rho <= 1e12 * mu``).
Every layer that checks parameters
asks the rule: `Rule.holds` in Python (the plant, the simulator, the harness's
expected return codes), `Rule.c_condition` in the generated C (``params_set`` and
``step``), `Rule.text` in headers, errors and docs. Finiteness is checked before
any rule, everywhere.

Examples
--------
>>> r = Rule(("j1", "j2"), ">=", ("j3",), "the triangle inequality")
>>> r.text()
'j1 + j2 >= j3'
>>> r.holds({"j1": 1.0, "j2": 1.0, "j3": 3.0})
False
>>> r.c_condition({"j1": 0, "j2": 1, "j3": 2})
'v[0] + v[1] >= v[2]'
>>> cap = Rule(("t_guess",), "<=", (), "the cap on Tr", const=100.0)
>>> cap.text(), cap.c_condition({"t_guess": 4})
('t_guess <= 100', 'v[4] <= (rbsteer_real)100')
>>> cap.breaking({"t_guess": 20.0})
{'t_guess': 101.0}
>>> Rule(("rho",), "<=", ("mu",), scale=1e12).text()
'rho <= 1e+12 * mu'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from .errors import ParameterError

__all__ = ["OPS", "Rule", "check_values", "positive"]

OPS = (">", ">=", "<", "<=")
_NEGATION = {">": "<=", ">=": "<", "<": ">=", "<=": ">"}


def _number(v: float) -> str:
    """The shorter of repr and %g that reads back as v exactly (a literal for Python, C and people)."""
    short = f"{v:g}"
    return short if float(short) == v and len(short) < len(repr(v)) else repr(v)


_COMPARE = {">": lambda a, b: a > b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b, "<=": lambda a, b: a <= b}


@dataclass(frozen=True)
class Rule:
    """``sum(lhs) op scale * sum(rhs) + const`` over parameter names; ``label`` says what the rule is."""

    lhs: tuple
    op: str
    rhs: tuple = ()
    label: str = ""
    consequence: str = ""  # what a violation means, e.g. "no rigid body has these principal moments"
    scale: float = 1.0
    const: float = 0.0

    def __post_init__(self):
        for side in (self.lhs, self.rhs):
            if not isinstance(side, tuple) or not all(isinstance(n, str) for n in side):
                raise ValueError(f"a rule's sides are tuples of parameter names, got {side!r}")
        if self.op not in OPS:
            raise ValueError(f"rule operator {self.op!r} is not one of {OPS}")
        if not self.lhs:
            raise ValueError("a rule needs at least one parameter on its left-hand side")
        for what, v in (("scale", self.scale), ("const", self.const)):
            if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(v):
                raise ValueError(f"a rule's {what} is a finite number, got {v!r}")
        if self.scale <= 0:
            raise ValueError(f"a rule's scale is > 0, got {self.scale!r}")

    @property
    def names(self) -> tuple:
        return tuple(self.lhs) + tuple(self.rhs)

    @property
    def is_sign(self) -> bool:
        """A sign rule on one parameter: ``p > 0`` or ``p >= 0``."""
        return len(self.lhs) == 1 and not self.rhs and self.const == 0 and self.op in (">", ">=")

    @staticmethod
    def _side(names) -> str:
        return " + ".join(names) if names else "0"

    def _right(self, side: str, number) -> str:
        """The right-hand side written with ``side`` (the rhs sum) and ``number`` (how a constant is spelt)."""
        if not self.rhs:
            return number(self.const)
        if self.scale != 1:
            side = f"{number(self.scale)} * " + (f"({side})" if len(self.rhs) > 1 else side)
        return side + (f" + {number(self.const)}" if self.const else "")

    def text(self) -> str:
        if self.scale == 1 and not self.const:
            return f"{self._side(self.lhs)} {self.op} {self._side(self.rhs)}"
        return f"{self._side(self.lhs)} {self.op} {self._right(self._side(self.rhs), _number)}"

    def _sides(self, values) -> tuple:
        a = sum((values[n] for n in self.lhs), 0.0)
        b = sum((values[n] for n in self.rhs), 0.0)
        return a, (self.scale * b if self.scale != 1 else b) + self.const

    def holds(self, values) -> bool:
        """Evaluate on a mapping name -> float (NaN makes every rule fail)."""
        return bool(_COMPARE[self.op](*self._sides(values)))

    def c_condition(self, index, var: str = "v") -> str:
        """The rule as a C condition on ``var[i]``, ``index`` mapping a name to its position (a design
        number typed for the working precision: ``(rbsteer_real)100.0``)."""

        def side(names):
            return " + ".join(f"{var}[{index[n]}]" for n in names) if names else "0"

        if self.scale == 1 and not self.const:
            return f"{side(self.lhs)} {self.op} {side(self.rhs)}"
        return f"{side(self.lhs)} {self.op} {self._right(side(self.rhs), lambda v: f'(rbsteer_real){_number(v)}')}"

    def breaking(self, values) -> dict:
        """``values`` with the first left-hand parameter moved just past the rule's edge (by 1e-3 of the
        edge, at least 1): a vector that breaks this rule, for the harness's expected refusals."""
        a, b = self._sides(values)
        n = self.lhs[0]
        step = max(1.0, 1e-3 * abs(b))
        edge = b - (a - values[n])
        return dict(values, **{n: edge - step if self.op in (">", ">=") else edge + step})

    def violation(self, values, units=None, subject: str = "parameters") -> str:
        """One line naming the broken rule with the values that break it."""
        if self.is_sign:
            (n,) = self.lhs
            unit = f" {units[n]}" if units and units.get(n) not in (None, "", "1") else ""
            return f"{n} = {values[n]!r}{unit} must be {self.op} 0"
        lhs = " + ".join(repr(values[n]) for n in self.lhs)
        rhs = self._right(" + ".join(repr(values[n]) for n in self.rhs), _number) if (self.scale != 1 or self.const) \
            else " + ".join(repr(values[n]) for n in self.rhs) or "0"
        label = f"{self.label} " if self.label else ""
        tail = f": {self.consequence}" if self.consequence else ""
        return f"{subject} violate {label}{self.text()} ({lhs} {_NEGATION[self.op]} {rhs}){tail}"


def positive(name: str, strict: bool = True) -> Rule:
    """The sign rule ``name > 0`` (or ``>= 0``)."""
    return Rule((name,), ">" if strict else ">=")


def check_values(names, values, rules, units=None, what: str = "parameter") -> tuple:
    """Validate ``values`` (in the order of ``names``): real, finite, then every rule.

    Raises
    ------
    ParameterError
        Naming the first value that is not a finite real number, or the first broken rule.
    """
    values = tuple(values)
    if len(values) != len(names):
        raise ParameterError(f"{len(names)} {what}s ({', '.join(names)}) needed, got {len(values)}")
    for n, v in zip(names, values):
        if isinstance(v, bool) or not isinstance(v, Real):
            raise ParameterError(f"{what} {n} = {v!r} is not a real number")
        if not math.isfinite(v):
            raise ParameterError(f"{what} {n} = {v!r} is not finite")
    mapping = dict(zip(names, values))
    for r in rules:
        if not r.holds(mapping):
            raise ParameterError(f"{what} {r.violation(mapping, units)}" if r.is_sign
                                 else r.violation(mapping, units, subject=f"{what} values"))
    return values

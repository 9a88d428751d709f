"""Parameter validity rules as data: one rule, rendered for Python, for C and for people.

A rule compares two sums of parameters, ``sum(lhs) op sum(rhs)`` with ``op`` one
of ``>`` and ``>=`` (an empty side is 0). Every layer that checks parameters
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from .errors import ParameterError

__all__ = ["OPS", "Rule", "check_values", "positive"]

OPS = (">", ">=")
_NEGATION = {">": "<=", ">=": "<"}


@dataclass(frozen=True)
class Rule:
    """``sum(lhs) op sum(rhs)`` over parameter names; ``label`` says what the rule is."""

    lhs: tuple
    op: str
    rhs: tuple = ()
    label: str = ""
    consequence: str = ""  # what a violation means, e.g. "no rigid body has these principal moments"

    def __post_init__(self):
        for side in (self.lhs, self.rhs):
            if not isinstance(side, tuple) or not all(isinstance(n, str) for n in side):
                raise ValueError(f"a rule's sides are tuples of parameter names, got {side!r}")
        if self.op not in OPS:
            raise ValueError(f"rule operator {self.op!r} is not one of {OPS}")
        if not self.lhs:
            raise ValueError("a rule needs at least one parameter on its left-hand side")

    @property
    def names(self) -> tuple:
        return tuple(self.lhs) + tuple(self.rhs)

    @property
    def is_sign(self) -> bool:
        """A sign rule on one parameter: ``p > 0`` or ``p >= 0``."""
        return len(self.lhs) == 1 and not self.rhs

    @staticmethod
    def _side(names) -> str:
        return " + ".join(names) if names else "0"

    def text(self) -> str:
        return f"{self._side(self.lhs)} {self.op} {self._side(self.rhs)}"

    def holds(self, values) -> bool:
        """Evaluate on a mapping name -> float (NaN makes every rule fail)."""
        a = sum((values[n] for n in self.lhs), 0.0)
        b = sum((values[n] for n in self.rhs), 0.0)
        return bool(a > b) if self.op == ">" else bool(a >= b)

    def c_condition(self, index, var: str = "v") -> str:
        """The rule as a C condition on ``var[i]``, ``index`` mapping a name to its position."""

        def side(names):
            return " + ".join(f"{var}[{index[n]}]" for n in names) if names else "0"

        return f"{side(self.lhs)} {self.op} {side(self.rhs)}"

    def violation(self, values, units=None, subject: str = "parameters") -> str:
        """One line naming the broken rule with the values that break it."""
        if self.is_sign:
            (n,) = self.lhs
            unit = f" {units[n]}" if units and units.get(n) not in (None, "", "1") else ""
            return f"{n} = {values[n]!r}{unit} must be {self.op} 0"
        lhs = " + ".join(repr(values[n]) for n in self.lhs)
        rhs = " + ".join(repr(values[n]) for n in self.rhs) or "0"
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

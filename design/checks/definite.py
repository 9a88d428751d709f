"""Sign-definiteness of a polynomial in given variables, decided exactly.

Two forms are recognised: a sum of even powers of single variables (the shape of
every built-in V and V-dot), and a quadratic form (decided by Sylvester's
criterion). Anything else is reported as undecided, never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..text import fmt

__all__ = ["Definiteness", "classify"]


@dataclass
class Definiteness:
    """The sign structure of an expression in variables ``vars``."""

    sign: int | None  # +1 nonnegative, -1 nonpositive, None undecided
    present: tuple  # variables it depends on
    missing: tuple  # variables of ``vars`` it does not depend on
    conditions: list = field(default_factory=list)  # parameter inequalities assumed (text)
    radially_unbounded: bool = False
    method: str = ""

    @property
    def definite(self) -> bool:
        """Definite in ``vars``: signed and depending on all of them."""
        return self.sign is not None and not self.missing


def _sign_of(c):
    """+1, -1 or None (sign not fixed by the symbols' assumptions), and the condition for +1."""
    if c.is_positive:
        return 1
    if c.is_negative:
        return -1
    return None


def classify(expr, variables, want: int) -> Definiteness:
    """Decide whether ``expr`` is sign-``want`` (+1 or -1) definite in ``variables``.

    Coefficients whose sign the symbols' assumptions do not fix become
    conditions (``c > 0`` for the wanted sign).
    """
    vs = tuple(variables)
    expr = sp.expand(expr)
    present = tuple(v for v in vs if expr.has(v))
    missing = tuple(v for v in vs if v not in present)
    if expr == 0:
        return Definiteness(None, (), vs, method="identically zero")
    try:
        poly = sp.Poly(expr, *present)
    except sp.PolynomialError:
        odd = sorted({fmt(a) for a in expr.atoms(sp.Function, sp.Pow)  # by the design's names, not _x1
                      if isinstance(a, sp.Function) or not a.exp.is_Integer})
        what = f"it contains {', '.join(odd)}" if odd else "a rational function"
        return Definiteness(None, present, missing, method=f"not a polynomial ({what}); "
                                                           "only polynomial forms are classified")
    if any(c.free_symbols & set(vs) for c in poly.coeffs()):
        return Definiteness(None, present, missing, method="not polynomial in the variables")
    terms = poly.terms()
    if any(sum(m) == 0 for m, _ in terms):
        return Definiteness(None, present, missing, method="nonzero at the origin")
    conditions = []
    if all(sum(1 for k in m if k) == 1 and sum(m) % 2 == 0 for m, _ in terms):
        for _, c in terms:
            s = _sign_of(c)
            if s is None:
                conditions.append(f"{sp.sstr(want * c)} > 0")
            elif s != want:
                return Definiteness(None, present, missing, method="sum of even powers with a wrong-sign term")
        return Definiteness(want, present, missing, conditions, radially_unbounded=True,
                            method="sum of even powers of single variables")
    if all(sum(m) == 2 for m, _ in terms):
        H = sp.hessian(expr, present) * sp.Rational(want, 2)
        for k in range(1, len(present) + 1):
            minor = sp.factor(H[:k, :k].det())
            s = _sign_of(minor)
            if minor.is_zero is not True and s is None:
                conditions.append(f"{sp.sstr(minor)} > 0")
            elif minor.is_zero or s < 0:
                return Definiteness(None, present, missing, method="quadratic form, Sylvester's criterion fails")
        return Definiteness(want, present, missing, conditions, radially_unbounded=True,
                            method="quadratic form, Sylvester's criterion")
    return Definiteness(None, present, missing, method="form not recognised")

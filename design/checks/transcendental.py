"""Exact identities beyond rational functions: transcendental and algebraic subterms as symbols.

``lhs == rhs`` is decided by replacing, innermost first, every subterm that is
not rational (``tanh(g)``, ``atan(g)``, ``exp(g)``, ``sign(g)``, ``sin(g)``, ``cos(g)``,
``q**(m/n)``) by a fresh symbol, and reducing the numerator of ``lhs - rhs`` modulo the
algebraic relations among them (``r**n = q`` for a root of a positive q,
``s**2 = 1`` for a sign away from 0, ``c**2 + s**2 = 1`` for the cosine and the sine
of one argument, after multiple angles and sums are expanded: sin(2 g) = 2 sin g cos g).
SymPy's derivatives of these functions are in the same symbols (tanh' = 1 - tanh^2,
exp' = exp, atan' = 1/(1 + g^2), sin' = cos, cos' = -sin), so a V-dot identity becomes
a polynomial identity. A zero remainder proves the
identity for every value of the symbols, hence for the functions: ``holds``,
exact. A nonzero remainder proves nothing by itself (tanh and exp satisfy
relations the reduction does not know), so the difference is then evaluated at
random points in 30-digit arithmetic: a point where it is clearly nonzero is a
counterexample (``fails``, numerical); if it vanishes at every point the verdict
is ``undecided``, with the remainder as the reason.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["Reduction", "is_rational", "reduce_identity"]

#: Functions whose derivative is a distribution: a V-dot that needs one is not an identity of functions.
_DISTRIBUTIONS = (sp.DiracDelta, sp.Heaviside)
_POINTS, _DIGITS = 24, 30


@dataclass
class Reduction:
    """Outcome of `reduce_identity`."""

    holds: bool
    decided: bool
    residual: sp.Expr  # the reduced remainder (0 when the identity holds), in the original functions
    conditions: list = field(default_factory=list)  # expressions that must be != 0 (denominators, sign args)
    domain: list = field(default_factory=list)  # worded conditions ("1 - x1 > 0") for the roots
    method: str = ""
    counterexample: dict | None = None


def _non_integer_pow(a) -> bool:
    return isinstance(a, sp.Pow) and not (a.exp.is_Integer)


def _special(a) -> bool:
    return isinstance(a, sp.Function) or _non_integer_pow(a)


def is_rational(expr) -> bool:
    """Whether ``expr`` is a rational function of its symbols (no function applications, integer powers)."""
    return not any(_special(a) for a in sp.preorder_traversal(sp.sympify(expr)))


def _exact_floats(expr):
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: sp.Rational(repr(float(f))) for f in floats}) if floats else expr


def _abstract(expr):
    """(expression in fresh symbols, [(symbol, original subterm, relation or None)], domain, nonzero)."""
    expr = expr.replace(sp.Abs, lambda g: g * sp.sign(g))
    if expr.has(sp.sin, sp.cos):  # one pair of symbols per angle: sin(2 g), sin(g + h) in sin g, cos g, ...
        expr = sp.expand_trig(expr)
    table, domain, nonzero = [], [], []
    back = {}
    sines = {}  # the argument of each sin(g) seen -> its symbol: cos(g) gets c**2 + s**2 - 1
    while True:
        specials = {a for a in sp.preorder_traversal(expr) if _special(a)}
        inner = [a for a in specials if not any(_special(b) for arg in a.args for b in sp.preorder_traversal(arg))]
        if not inner:
            return expr, table, domain, nonzero, back
        subs = {}
        roots = {}
        for a in inner:
            if _non_integer_pow(a):
                roots.setdefault(a.base, []).append(a)
                continue
            t = sp.Dummy(f"{type(a).__name__}{len(table)}", real=True)
            original = a.xreplace(back)
            rel = None
            if isinstance(a, sp.sign):
                rel = t**2 - 1
                nonzero.append(a.args[0].xreplace(back))
            table.append((t, original, rel))
            if isinstance(a, sp.sin):
                sines[a.args[0]] = t
            subs[a] = t
            back[t] = original
        for a, t in subs.items():  # cos(g) of a sine's argument: c**2 + s**2 = 1
            if isinstance(a, sp.cos) and a.args[0] in sines:
                k = next(i for i, row in enumerate(table) if row[0] == t)
                table[k] = (t, table[k][1], t**2 + sines[a.args[0]] ** 2 - 1)
        for base, pows in roots.items():
            n = math.lcm(*(int(sp.Rational(p.exp).q) for p in pows)) if all(p.exp.is_Rational for p in pows) else 0
            if n == 0:
                raise ValueError(f"the power {pows[0].xreplace(back)} has an irrational exponent")
            r = sp.Dummy(f"root{len(table)}", positive=True)
            original_base = base.xreplace(back)
            table.append((r, original_base ** sp.Rational(1, n), r**n - base))
            back[r] = original_base ** sp.Rational(1, n)
            if original_base.is_positive is not True:
                domain.append(f"{sp.sstr(original_base)} > 0")
            for p in pows:
                subs[p] = r ** int(p.exp * n)
        expr = expr.xreplace(subs)


def _reduce(num, table):
    """The numerator reduced modulo the relations, outermost symbol first."""
    for sym, _, rel in reversed(table):
        if rel is None:
            continue
        num = sp.expand(num)
        if num.has(sym):
            num = sp.rem(num, rel, sym)
            num = sp.fraction(sp.together(num))[0]
    return sp.expand(num)


def _sample(expr, rng):
    """Random values for the free symbols of ``expr`` (positive symbols positive)."""
    point = {}
    for s in sorted(expr.free_symbols, key=str):
        mag = 10 ** rng.uniform(-1, 0.5)
        point[s] = sp.Float(mag if s.is_positive or s.is_nonnegative else mag * rng.choice((-1, 1)), _DIGITS)
    return point


def _counterexample(diff, scale, conditions, seed=0):
    rng = random.Random(seed)
    zero_seen = 0
    for _ in range(_POINTS):
        point = _sample(diff + scale, rng)
        try:
            if any(abs(sp.N(c.xreplace(point), _DIGITS)) < 1e-12 for c in conditions):
                continue
            v = sp.N(diff.xreplace(point), _DIGITS)
            size = sp.N(scale.xreplace(point), _DIGITS)
        except (TypeError, ValueError, ZeroDivisionError):
            continue
        if not (v.is_real and size.is_real):  # a root of a negative quantity: outside the domain
            continue
        if abs(v) > sp.Float(10) ** (8 - _DIGITS) * (1 + abs(size)):
            return point, v
        zero_seen += 1
    return None, zero_seen


def reduce_identity(lhs, rhs) -> Reduction:
    """Decide ``lhs == rhs`` with non-rational subterms as symbols (see the module docstring)."""
    lhs, rhs = _exact_floats(sp.sympify(lhs)), _exact_floats(sp.sympify(rhs))
    diff = lhs - rhs
    if diff.has(*_DISTRIBUTIONS):
        bad = sorted({sp.sstr(a) for a in diff.atoms(*_DISTRIBUTIONS)})
        return Reduction(False, False, diff, method=(
            f"V-dot needs the derivative of a discontinuous function ({', '.join(bad)}): V is not "
            "differentiable there, so a V-dot identity does not apply; use abs_ or sign only in the law, "
            "or a smooth saturation (sat, tanh) in V"))
    work, table, domain, nonzero, back = _abstract(diff)
    num, den = sp.fraction(sp.together(work))
    residual = _reduce(num, table)
    named = ", ".join(sorted(sp.sstr(o) for _, o, _ in table)) or "none"  # sorted: the same text in any process
    conditions = []
    for side in (lhs, rhs):
        d_side = sp.fraction(sp.together(_abstract(side)[0]))[1]
        if d_side.free_symbols:
            try:
                factors = [f for f, _ in sp.factor_list(d_side)[1]]
            except sp.PolynomialError:
                factors = [d_side]
            for f in factors:
                f = f.xreplace(back)
                if f.is_nonzero is not True and not f.is_positive and f not in conditions:
                    conditions.append(f)
    conditions += [g for g in nonzero if g not in conditions]
    if residual == 0:
        how = (f"exact: with the subterms {named} as symbols, the numerator of V-dot computed - V-dot claimed "
               "reduces to 0 modulo their algebraic relations" if table else
               "exact: V-dot computed - V-dot claimed cancels to 0 term by term")
        return Reduction(True, True, sp.Integer(0), conditions, domain, method=how)
    point, info = _counterexample(diff, abs(lhs) + abs(rhs), conditions)
    shown = residual.xreplace(back)
    if point is not None:
        where = ", ".join(f"{sp.sstr(k)} = {float(v):.6g}" for k, v in point.items())
        return Reduction(False, True, shown, conditions, domain, counterexample=point, method=(
            f"numerical counterexample: V-dot computed - V-dot claimed = {float(info):.6g} at {where} "
            f"({_DIGITS}-digit arithmetic), with the subterms {named} as symbols the remainder is {sp.sstr(shown)}"))
    return Reduction(False, False, shown, conditions, domain, method=(
        f"not decided: with the subterms {named} as symbols the remainder {sp.sstr(shown)} does not reduce "
        f"to 0, yet it vanishes at {info} random points ({_DIGITS} digits); an identity among these "
        "functions that the reduction does not know may make it 0"))

"""Expressions as text for evidence, tables and headers: one line, error coordinates by name."""

from __future__ import annotations

import sympy as sp

__all__ = ["conds_text", "fmt", "names", "plain"]


def plain(expr):
    """``expr`` with its Dummy symbols (error coordinates) replaced by plain symbols of the same name."""
    expr = sp.sympify(expr)
    return expr.xreplace({d: sp.Symbol(d.name) for d in expr.atoms(sp.Dummy)})


def fmt(expr) -> str:
    """An expression as one line of text."""
    if isinstance(expr, (list, tuple)):
        return sp.sstr([plain(e) for e in expr])
    return sp.sstr(plain(expr))


def conds_text(conds) -> str:
    """Conditions ``c != 0`` (expressions) or already-worded conditions (strings), joined by 'and'."""
    return " and ".join(c if isinstance(c, str) else f"{fmt(c)} != 0" for c in conds)


def names(vs) -> str:
    """Symbols by name, comma-separated."""
    return ", ".join(v.name if isinstance(v, sp.Symbol) else str(v) for v in vs)

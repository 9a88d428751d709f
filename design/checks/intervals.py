"""Interval arithmetic over SymPy expressions, vectorised over boxes, and a branch-and-bound certifier.

`enclosure` evaluates an expression on many boxes at once (numpy arrays of
lower and upper ends) and returns an interval containing its range on each box.
Every operation rounds outward by 8 machine epsilons relative (more than 4
units in the last place), so the enclosure is a proof up to the accuracy of the
platform's libm (IEEE arithmetic is correctly rounded; numpy's tanh, atan, exp,
sin, cos, sqrt are within a few ulps; a crest or a trough of sin and cos inside a box
gives its exact 1 or -1). `certify` proves that every point of a region
{g <= c} inside a box satisfies ``lo_k <= h_k <= hi_k``, by splitting boxes
until each one is either outside the region or inside the constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

__all__ = ["Certificate", "certify", "enclosure"]

#: Outward rounding per operation: 8 machine epsilons relative (over 4 ulps) and a subnormal absolute.
_REL, _ABS = 8 * np.finfo(float).eps, 1e-300


def _out(lo, hi):
    return lo - (np.abs(lo) * _REL + _ABS), hi + (np.abs(hi) * _REL + _ABS)


def _mul(a, b):
    (al, ah), (bl, bh) = a, b
    with np.errstate(invalid="ignore"):
        p = np.stack([al * bl, al * bh, ah * bl, ah * bh])
    p = np.where(np.isnan(p), 0.0, p)  # 0 * inf: the factor that is exactly 0 wins
    return _out(p.min(axis=0), p.max(axis=0))


def _pow(a, n):
    lo, hi = a
    if n == 0:
        return np.ones_like(lo), np.ones_like(hi)
    if n < 0:
        rl, rh = _pow(a, -n)
        bad = (rl <= 0) & (rh >= 0)
        with np.errstate(divide="ignore"):
            lo_r, hi_r = 1.0 / rh, 1.0 / rl
        return _out(np.where(bad, -np.inf, lo_r), np.where(bad, np.inf, hi_r))
    pl, ph = lo**n, hi**n
    if n % 2:
        return _out(pl, ph)
    straddle = (lo < 0) & (hi > 0)
    return _out(np.where(straddle, 0.0, np.minimum(pl, ph)), np.maximum(pl, ph))


_MONOTONE = {sp.tanh: np.tanh, sp.atan: np.arctan, sp.exp: np.exp}


#: Beyond this |v| the float crest positions 2 k pi + pi/2 are too coarse to place: sin and cos get [-1, 1].
_TRIG_EXACT = 2.0**26


def _sin(a, cos: bool = False):
    """sin (or cos) over [lo, hi]: its values at the ends, widened outward, and 1 (or -1) where a crest (or a
    trough) may lie inside: one is counted inside when it lies within a margin of the interval (its float
    position is off by a few ulps of |v|). [-1, 1] over a period or more, beyond `_TRIG_EXACT`, or an end
    infinite; NaN where an end is NaN (an undefined argument, as the other rules give)."""
    lo, hi = a
    f = np.cos if cos else np.sin
    with np.errstate(invalid="ignore"):
        f_lo, f_hi = f(lo), f(hi)
        scale = np.maximum(np.abs(lo), np.abs(hi))
        margin = 16 * np.finfo(float).eps * np.maximum(scale, 1.0)
        first = 0.0 if cos else np.pi / 2  # the crests of cos at 2 k pi, of sin at 2 k pi + pi/2
        crest = np.ceil((lo - margin - first) / (2 * np.pi)) * 2 * np.pi + first <= hi + margin
        trough = np.ceil((lo - margin - first - np.pi) / (2 * np.pi)) * 2 * np.pi + first + np.pi <= hi + margin
    whole = ~(np.isfinite(lo) & np.isfinite(hi)) | (hi - lo >= 2 * np.pi) | (scale >= _TRIG_EXACT)
    pad = 8 * np.finfo(float).eps  # the library's few ulps, absolutely (a value near a zero has no relative bound)
    out_lo, out_hi = _out(np.minimum(f_lo, f_hi) - pad, np.maximum(f_lo, f_hi) + pad)
    out_lo = np.where(whole | trough, -1.0, np.maximum(out_lo, -1.0))
    out_hi = np.where(whole | crest, 1.0, np.minimum(out_hi, 1.0))
    undefined = np.isnan(lo) | np.isnan(hi)
    return np.where(undefined, np.nan, out_lo), np.where(undefined, np.nan, out_hi)


def _atan2(y, x):
    """atan2(y, x) over the box y x x: [-pi, pi] where the box meets the cut {x <= 0, y = 0} (the origin
    included); elsewhere atan2 is continuous on the box, and the angles of a convex set away from the origin
    and the cut are an interval whose ends are at its corners."""
    (yl, yh), (xl, xh) = y, x
    with np.errstate(invalid="ignore"):
        corners = np.stack([np.arctan2(a, b) for a in (yl, yh) for b in (xl, xh)])
    lo, hi = _out(corners.min(axis=0), corners.max(axis=0))
    cut = (xl <= 0) & (yl <= 0) & (yh >= 0)
    return np.where(cut, -np.pi - 1e-15, lo), np.where(cut, np.pi + 1e-15, hi)


def enclosure(expr, variables, lo, hi):
    """(lower, upper) of ``expr`` over the boxes ``lo[:, i] <= variables[i] <= hi[:, i]``."""
    index = {v: i for i, v in enumerate(variables)}
    n = lo.shape[0]

    def ev(e):
        if e in index:
            return lo[:, index[e]], hi[:, index[e]]
        if e.is_Number:
            v = float(e)
            return _out(np.full(n, v), np.full(n, v))
        if e.is_Add:
            acc_l, acc_h = ev(e.args[0])
            for arg in e.args[1:]:
                a_lo, a_hi = ev(arg)
                acc_l, acc_h = _out(acc_l + a_lo, acc_h + a_hi)
            return acc_l, acc_h
        if e.is_Mul:
            acc = ev(e.args[0])
            for arg in e.args[1:]:
                acc = _mul(acc, ev(arg))
            return acc
        if e.is_Pow and e.exp.is_Integer:
            return _pow(ev(e.base), int(e.exp))
        if e.is_Pow and e.exp == sp.Rational(1, 2):
            b_lo, b_hi = ev(e.base)
            return _out(np.sqrt(np.maximum(b_lo, 0.0)), np.where(b_hi < 0, np.nan, np.sqrt(np.maximum(b_hi, 0.0))))
        if e.is_Pow and e.exp == -sp.Rational(1, 2):
            return _pow(ev(sp.sqrt(e.base)), -1)
        if type(e) in _MONOTONE:
            f = _MONOTONE[type(e)]
            a_lo, a_hi = ev(e.args[0])
            return _out(f(a_lo), f(a_hi))
        if isinstance(e, (sp.sin, sp.cos)):
            return _sin(ev(e.args[0]), cos=isinstance(e, sp.cos))
        if isinstance(e, sp.atan2):
            return _atan2(ev(e.args[0]), ev(e.args[1]))
        if isinstance(e, sp.Abs):
            a_lo, a_hi = ev(e.args[0])
            straddle = (a_lo < 0) & (a_hi > 0)
            return np.where(straddle, 0.0, np.minimum(abs(a_lo), abs(a_hi))), np.maximum(abs(a_lo), abs(a_hi))
        raise ValueError(f"no interval rule for {sp.sstr(e)}")

    return ev(sp.sympify(expr))


@dataclass
class Certificate:
    """Outcome of `certify`: proved, or the box where it could not be (and whether a point there fails)."""

    proved: bool
    boxes: int  # boxes examined
    witness: np.ndarray | None = None  # a point in the region where a constraint fails (disproof)


def certify(g, c, constraints, variables, lo, hi, max_boxes=400_000, min_width=1e-9) -> Certificate:
    """Prove ``lo_k <= h_k(z) <= hi_k`` for every z in the box [lo, hi] with g(z) <= c.

    ``constraints`` is a list of (h_k, lo_k, hi_k). Gives up (not proved) after
    ``max_boxes`` boxes or below ``min_width``; a box centre in the region that
    breaks a constraint is returned as a witness.
    """
    box_lo, box_hi = np.array([lo], dtype=float), np.array([hi], dtype=float)
    funcs = [sp.lambdify(variables, h, "numpy") for h, _, _ in constraints]
    g_func = sp.lambdify(variables, g, "numpy")
    seen = 0
    while box_lo.shape[0]:
        seen += box_lo.shape[0]
        if seen > max_boxes:
            return Certificate(False, seen)
        g_lo, _ = enclosure(g, variables, box_lo, box_hi)
        keep = g_lo <= c
        box_lo, box_hi = box_lo[keep], box_hi[keep]
        if not box_lo.shape[0]:
            break
        ok = np.ones(box_lo.shape[0], dtype=bool)
        for h, a, b in constraints:
            h_lo, h_hi = enclosure(h, variables, box_lo, box_hi)
            ok &= (h_lo >= a) & (h_hi <= b)
        box_lo, box_hi = box_lo[~ok], box_hi[~ok]
        if not box_lo.shape[0]:
            break
        mid = (box_lo + box_hi) / 2
        cols = [mid[:, i] for i in range(mid.shape[1])]
        inside = np.asarray(g_func(*cols), dtype=float) <= c
        for (_, a, b), f in zip(constraints, funcs):
            v = np.broadcast_to(np.asarray(f(*cols), dtype=float), inside.shape)
            bad = inside & ((v < a) | (v > b))
            if bad.any():
                return Certificate(False, seen, mid[np.argmax(bad)])
        width = box_hi - box_lo
        if width.max() < min_width:
            return Certificate(False, seen)
        axis = np.argmax(width, axis=1)
        rows = np.arange(box_lo.shape[0])
        cut = mid[rows, axis]
        left_hi, right_lo = box_hi.copy(), box_lo.copy()
        left_hi[rows, axis] = cut
        right_lo[rows, axis] = cut
        box_lo, box_hi = np.concatenate([box_lo, right_lo]), np.concatenate([left_hi, box_hi])
    return Certificate(True, seen)

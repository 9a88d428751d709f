"""The region of guaranteed behaviour under input bounds: the largest level c* of V on which |tau| <= bound.

On {V <= c*} the law's inputs never reach their bounds, so a trajectory that
starts there never saturates (V decreases) and the unbounded V-dot proof holds
unchanged. c* is bracketed:

- above by a point: along many rays from the origin in the error coordinates
  the first point where an input reaches its bound; V there bounds c* from above
  (numerical search, every point evaluated);
- below by a proof: interval arithmetic with branch and bound
  (`design.checks.intervals.certify`) shows |tau_k| <= bound_k on all of
  {V <= c_lo}, which lies in an exactly computed box of the error coordinates.

The same two steps give the radius of the largest ball of states inside
{V <= c_lo}. Both need V positive definite and radially unbounded in the state
(a global change of coordinates); otherwise {V <= c} is unbounded for every c,
and a family of states with V -> 0 and |tau| -> infinity is looked for, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .intervals import certify
from .lyapunov import positivity

__all__ = ["REFERENCE_BOUNDS", "Region", "no_region_witness", "numeric_values", "saturation_region"]

#: Bounds (in the plant's input unit) at which c* is reported when the plant declares none.
REFERENCE_BOUNDS = (50.0, 500.0)
_RAYS, _GRID = 400, 100
_SHRINK = (1e-2, 0.05, 0.2, 0.5, 0.8, 0.95)


@dataclass
class Region:
    """c* in [c_lo, c_hi] (c_lo proved), and the ball radius r in [r_lo, r_hi] (r_lo proved)."""

    c_lo: float
    c_hi: float
    r_lo: float
    r_hi: float
    boxes: int


def numeric_values(cl) -> dict:
    """Symbol -> exact value: the plant's numeric values (its defaults on a free plant) and the default gains."""
    d = cl.design
    pl = d.plant
    every = dict(pl.evaluate(dict(zip(pl.param_names, [sp.Rational(repr(float(v))) for v in pl.numeric_values]))))
    every.update({g.name: sp.Rational(repr(float(g.default))) for g in d.gains})
    return {sym: every[name] for name, sym in cl.s.params.items() if isinstance(sym, sp.Symbol)}


def _half_widths(V, e, pos):
    """A function c -> half-widths of a box containing {V <= c} in e, from V's exact form."""
    if pos.method.startswith("sum of even powers"):
        terms = sp.Poly(sp.expand(V), *e).terms()
        coef = {}
        for m, a in terms:
            i = next(k for k, p in enumerate(m) if p)
            coef[i] = (float(a), m[i])
        return lambda c: np.array([(c / coef[i][0]) ** (1 / coef[i][1]) for i in range(len(e))])
    if pos.method.startswith("quadratic form"):
        A = np.array(sp.hessian(sp.expand(V), e).evalf(), dtype=float) / 2
        diag = np.diag(np.linalg.inv(A))
        return lambda c: np.sqrt(c * diag) * (1 + 1e-12)
    return None


def _first_crossing(funcs, limits, dirs, scale):
    """Along rays t d (t > 0), the first point where some |f_k| reaches its limit; (points, found mask)."""
    t = np.geomspace(1e-6, 1e6, _GRID) * scale
    pts = dirs[:, None, :] * t[None, :, None]
    cols = [pts[..., i] for i in range(dirs.shape[1])]
    over = np.zeros(pts.shape[:2], dtype=bool)
    for f, b in zip(funcs, limits):
        over |= np.abs(np.broadcast_to(f(*cols), over.shape)) >= b
    found = over.any(axis=1)
    k = np.argmax(over, axis=1)
    lo = np.where(k > 0, t[np.maximum(k - 1, 0)], 0.0)
    hi = t[k]
    for _ in range(40):
        mid = (lo + hi) / 2
        p = dirs * mid[:, None]
        c = [p[:, i] for i in range(dirs.shape[1])]
        bad = np.zeros(len(mid), dtype=bool)
        for f, b in zip(funcs, limits):
            bad |= np.abs(np.broadcast_to(f(*c), bad.shape)) >= b
        hi, lo = np.where(bad, mid, hi), np.where(bad, lo, mid)
    return dirs * hi[:, None], found


def _directions(n, rng):
    d = rng.normal(size=(_RAYS, n))
    return np.concatenate([np.eye(n), -np.eye(n), d / np.linalg.norm(d, axis=1, keepdims=True)])


def saturation_region(cl, bounds) -> Region | None:
    """c* and the ball radius for input bounds ``bounds`` (None: unbounded), at `numeric_values`.

    None when V is not positive definite in the state through a global change of coordinates.
    """
    pos, em = positivity(cl)
    if not (pos.definite and em.global_diffeo):
        return None
    e = cl.s.e
    vals = numeric_values(cl)
    V_e = cl.V_e.xreplace(vals)
    half = _half_widths(V_e, e, pos)
    if half is None:
        return None
    tau_x = cl.design.plant.physical(cl.u, cl.p)
    taus = [(sp.expand(sp.sympify(t).xreplace(em.inverse).xreplace(vals)), b)
            for t, b in zip(tau_x, bounds) if b is not None]
    at_zero = [float(t.xreplace({v: 0 for v in e})) for t, _ in taus]
    if any(abs(z) > b for z, (_, b) in zip(at_zero, taus)):
        return Region(0.0, 0.0, 0.0, 0.0, 0)
    rng = np.random.default_rng(0)
    funcs = [sp.lambdify(e, t, "numpy") for t, _ in taus]
    V_f = sp.lambdify(e, V_e, "numpy")
    pts, found = _first_crossing(funcs, [b for _, b in taus], _directions(len(e), rng), 1.0)
    c_hi = float(np.min(np.asarray(V_f(*[pts[found, i] for i in range(len(e))])))) if found.any() else np.inf
    boxes = 0
    c_lo = 0.0
    for s in _SHRINK:
        c = c_hi * (1 - s)
        h = half(c)
        cert = certify(V_e, c, [(t, -b, b) for t, b in taus], e, -h, h)
        boxes += cert.boxes
        if cert.proved:
            c_lo = c
            break
    # the largest ball of states in {V <= c_lo}
    x = cl.s.state
    V_x = cl.V.xreplace(vals)
    Vx_f = sp.lambdify(x, V_x, "numpy")
    pts, found = _first_crossing([Vx_f], [c_lo], _directions(len(x), rng), 1.0)
    r_hi = float(np.min(np.linalg.norm(pts[found], axis=1))) if found.any() else np.inf
    r_lo = 0.0
    norm2 = sum(v**2 for v in x)
    for s in _SHRINK:
        r = r_hi * (1 - s)
        cert = certify(norm2, r * r, [(V_x, -np.inf, c_lo)], x, -np.full(len(x), r), np.full(len(x), r))
        boxes += cert.boxes
        if cert.proved:
            r_lo = r
            break
    return Region(c_lo, c_hi, r_lo, r_hi, boxes)


def no_region_witness(cl, bounds):
    """A family of states x(delta) with V -> 0 and some |tau_k| -> infinity as delta -> 0+, or None.

    Searched along the zero set of V in the state: a free coordinate set to delta^-m and one coordinate
    moved by delta, decided by exact limits.
    """
    _, em = positivity(cl)
    delta = sp.Symbol("delta", positive=True)
    vals = numeric_values(cl)
    V = cl.V
    tau = [sp.sympify(t) for t, b in zip(cl.design.plant.physical(cl.u, cl.p), bounds)]
    state = cl.s.state
    for branch in em.zero_set:
        free = [v for v in state if v not in branch]
        for f in free:
            for m in (2, 3):
                base = {v: (delta**-m if v == f else sp.Integer(0)) for v in free}
                point = {v: sp.sympify(branch[v]).xreplace(base).xreplace(vals) if v in branch else base[v]
                         for v in state}
                for s in state:
                    if s == f:
                        continue
                    moved = dict(point)
                    moved[s] = moved[s] + delta
                    if sp.limit(V.xreplace(moved).xreplace(vals), delta, 0, "+") != 0:
                        continue
                    for k, t in enumerate(tau):
                        if sp.limit(sp.Abs(t.xreplace(moved).xreplace(vals)), delta, 0, "+") is sp.oo:
                            return {"state": moved, "input": k, "delta": delta}
    return None

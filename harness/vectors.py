"""Test vectors for one design: random points over six decades, edge points, bad inputs.

Python computes every expected output with the same CasADi Functions that were
lowered to C (evaluated by CasADi's virtual machine, in double), and every
expected return code from the C API's documented contract (codegen.api).
For the float build the inputs are rounded to float first, as the C sees them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from codegen.api import CODE
from codegen.lowering import Lowered, control_tau, param_names, step, update

from .scale import Scaled

__all__ = ["Record", "block", "build_vectors", "write_vectors", "params_valid", "N_RANDOM"]

N_RANDOM = 1000
FLT_MAX = float(np.finfo(np.float32).max)
#: A finite |x| whose square overflows, per precision (every law has quadratic terms).
OVERFLOW_INPUT = {"double": 1e200, "float": 1e25}


@dataclass
class Record:
    kind: str  # C control, U update, S step, P params_set
    rc: int
    inputs: list
    expected: list
    scales: list = field(default_factory=list)
    note: str = ""


def params_valid(design, p) -> bool:
    """The C's parameter check: finite, j > 0, triangle inequalities, positive gains > 0."""
    p = [float(v) for v in p]
    if not all(np.isfinite(p)):
        return False
    j1, j2, j3 = p[:3]
    if not (j1 > 0 and j2 > 0 and j3 > 0):
        return False
    if j1 + j2 < j3 or j2 + j3 < j1 or j3 + j1 < j2:
        return False
    return all(v > 0 for v, g in zip(p[3:], design.gains) if g.positive)


def _round(values, real):
    arr = np.asarray(values, dtype=float)
    if real == "float":
        with np.errstate(over="ignore"):
            arr = arr.astype(np.float32).astype(float)
    return arr


def _evaluate(low: Lowered, kind, x, xi, p, dt):
    """Expected outputs (double, CasADi VM) for one record."""
    if kind == "C":
        u, tau = low.control(x, xi, p)
        return np.concatenate([u.full().ravel(), tau.full().ravel()])
    if kind == "U":
        return low.update(x, xi, p).full().ravel()
    tau, xi_next = low.step(x, xi, p, dt)
    return np.concatenate([tau.full().ravel(), xi_next.full().ravel()])


def _scales(low: Lowered, kind, x, xi, p, dt):
    """Rounding-error scales of the same outputs (`Scaled` through the plain-arithmetic laws)."""
    d = low.design
    sx, sxi, sp_ = [Scaled(v) for v in x], [Scaled(v) for v in xi], [Scaled(v) for v in p]
    if kind == "C":
        u, tau = control_tau(d, sx, sxi, sp_)
        out = list(u) + list(tau)
    elif kind == "U":
        out = list(update(d, sx, sxi, sp_))
    else:
        tau, xi_next = step(d, sx, sxi, sp_, Scaled(dt), low.method)
        out = list(tau) + list(xi_next)
    return [float(o.s) if isinstance(o, Scaled) else abs(float(o)) for o in out]


def _record(low: Lowered, real, kind, x, xi, p, dt=None, note=""):
    d = low.design
    x, xi, p = _round(x, real), _round(xi, real), _round(p, real)
    dt_r = float(_round([dt], real)[0]) if dt is not None else None
    inputs = list(x) + list(xi) + list(p) + ([dt_r] if kind == "S" else [])
    n_out = {"C": 4, "U": low.nxi, "S": 2 + low.nxi}[kind]
    zeros = [0.0] * n_out
    if not np.all(np.isfinite(x)):
        return Record(kind, CODE["ERR_X"], inputs, zeros, zeros, note)
    if kind == "S" and not (np.isfinite(dt_r) and dt_r > 0):
        return Record(kind, CODE["ERR_DT"], inputs, zeros, zeros, note)
    if not params_valid(d, p):
        return Record(kind, CODE["ERR_PARAM"], inputs, zeros, zeros, note)
    if not np.all(np.isfinite(xi)):
        return Record(kind, CODE["ERR_STATE"], inputs, zeros, zeros, note)
    with np.errstate(all="ignore"):
        out = _evaluate(low, kind, x, xi, p, dt_r)
    limit = FLT_MAX if real == "float" else np.inf
    if not np.all(np.isfinite(out)) or np.any(np.abs(out) > limit):
        return Record(kind, CODE["ERR_RESULT"], inputs, zeros, zeros, note)
    with np.errstate(all="ignore"):
        scales = _scales(low, kind, x, xi, p, dt_r)
    return Record(kind, CODE["OK"], inputs, list(out), scales, note)


def _random_params(design, rng):
    while True:
        j = rng.uniform(100.0, 1000.0, 3)
        if params_valid(design, list(j) + [1.0] * len(design.gains)):
            break
    return list(j) + list(rng.uniform(0.1, 10.0, len(design.gains)))


def _signed_magnitudes(rng, n):
    return 10.0 ** rng.uniform(-3, 2, n) * rng.choice([-1.0, 1.0], n)


def build_vectors(low: Lowered, real: str = "double", n_random: int = N_RANDOM, seed: int = 2017) -> list[Record]:
    """Every record for one design and precision (see the module docstring)."""
    d = low.design
    rng = np.random.default_rng(seed)
    nxi = low.nxi
    recs: list[Record] = []
    p0 = list(d.plant.numeric_inertia) + [g.default for g in d.gains]

    def all_kinds(x, xi, p, dt, note):
        for kind in ("C", "U", "S"):
            recs.append(_record(low, real, kind, x, xi, p, dt, note))

    for _ in range(n_random):
        all_kinds(_signed_magnitudes(rng, 3), _signed_magnitudes(rng, nxi), _random_params(d, rng),
                  10.0 ** rng.uniform(-4, -1), "random")
    all_kinds([0, 0, 0], [0] * nxi, p0, 1e-3, "zeros")
    for c in (0.5, -2.0, 1e-3, 1e2):
        all_kinds([0, 0, c], [0] * nxi, p0, 1e-3, "x on the x3 axis")
        if nxi:
            all_kinds([0, 0, c], [-c] + [0] * (nxi - 1), p0, 1e-3, "closed-loop equilibrium x3 = -eta")
    big = OVERFLOW_INPUT[real]
    all_kinds([big, big, big], [0] * nxi, p0, 1e-3, "overflow")
    if nxi:
        all_kinds([1, 1, 1], [big] * nxi, p0, 1e-3, "huge controller state")
    x1, xi1 = [0.3, -0.2, 0.1], [0.05] * nxi
    for bad in (np.nan, np.inf, -np.inf):
        for i in range(3):
            x = list(x1)
            x[i] = bad
            all_kinds(x, xi1, p0, 1e-3, "non-finite x")
        for i in range(nxi):
            xi = list(xi1)
            xi[i] = bad
            all_kinds(x1, xi, p0, 1e-3, "non-finite state")
        for i in range(len(p0)):
            p = list(p0)
            p[i] = bad
            all_kinds(x1, xi1, p, 1e-3, "non-finite parameter")
    for dt in (np.nan, np.inf, 0.0, -1e-3):
        recs.append(_record(low, real, "S", x1, xi1, p0, dt, "bad dt"))
    unphysical = [[0.0] + p0[1:], [-900.0] + p0[1:], p0[:2] + [p0[0] + p0[1] + 1.0] + p0[3:]]
    unphysical += [p0[:3 + i] + [0.0] + p0[4 + i:] for i, g in enumerate(d.gains) if g.positive]
    for p in unphysical:
        all_kinds(x1, xi1, p, 1e-3, "unphysical parameter")
    for p in [_random_params(d, rng) for _ in range(20)] + unphysical + [[np.nan] * len(p0)]:
        pr = list(_round(p, real))
        ok = params_valid(d, pr)
        recs.append(Record("P", CODE["OK"] if ok else CODE["ERR_PARAM"], pr, pr, [abs(v) for v in pr],
                           "params_set"))
    return recs


def block(vals) -> str:
    """A count, then the values in shortest round-trip form (what harness.c reads with strtod)."""
    return f"{len(vals)} " + " ".join(repr(float(v)) for v in vals)


def write_vectors(path, low: Lowered, records: list[Record], real: str) -> None:
    """The text format read by harness.c: one record a line, a count before each block."""
    with open(path, "w", encoding="ascii") as fh:
        fh.write(f"# rbsteer vectors: design {low.design.name}, {real} build, method {low.method}\n")
        fh.write(f"# parameters: {' '.join(param_names(low.design))}\n")
        for r in records:
            fh.write(f"{r.kind} {r.rc} {block(r.inputs)} {block(r.expected)} {block(r.scales)}\n")

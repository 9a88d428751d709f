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
from codegen.guards import guards_hold, requirement_guards
from codegen.lowering import Lowered, control_tau, param_names, step, update

from .scale import Scaled

__all__ = ["Record", "block", "build_vectors", "write_vectors", "params_valid", "probe_state", "unphysical_params",
           "rule_edges", "N_RANDOM"]

N_RANDOM = 1000
FLT_MAX = float(np.finfo(np.float32).max)
EPS = {"double": float(np.finfo(np.float64).eps), "float": float(np.finfo(np.float32).eps)}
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
    """The C's parameter check, from the same data: every value finite, every rule of the plant and gains
    (`Design.vector_valid`), and every guard of the requirement (`codegen.guards`)."""
    return design.vector_valid(p) and guards_hold(design, p)


def probe_state(n: int) -> list:
    """A fixed, generic state of n components with no zero: 0.3, -0.2, 0.1, 0.6, -0.4, ..."""
    return [(0.3, -0.2, 0.1)[i % 3] * (1 + i // 3) for i in range(n)]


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
    nu = d.plant.nu
    n_out = {"C": 2 * nu, "U": low.nxi, "S": nu + low.nxi}[kind]
    zeros = [0.0] * n_out
    if not np.all(np.isfinite(x)):
        return Record(kind, CODE["ERR_X"], inputs, zeros, zeros, note)
    if kind == "S" and not (np.isfinite(dt_r) and dt_r > 0):
        return Record(kind, CODE["ERR_DT"], inputs, zeros, zeros, note)
    if not params_valid(d, p):
        return Record(kind, CODE["ERR_PARAM"], inputs, zeros, zeros, note)
    if kind == "S" and not d.dt_allowed(p, dt_r, low.method):
        return Record(kind, CODE["ERR_DT"], inputs, zeros, zeros, note)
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


def _random_params(design, rng, tries: int = 1000):
    """Plant parameters around their defaults (x 10^U(-0.5, 0.5)) satisfying the rules, gains in [0.1, 10]."""
    pl = design.plant
    base = np.array(pl.numeric_values, float)
    gains = list(rng.uniform(0.1, 10.0, len(design.gains)))
    for _ in range(tries):
        cand = list(base * 10.0 ** rng.uniform(-0.5, 0.5, len(base))) + gains
        if params_valid(design, cand):
            return cand
    return list(base) + gains


def unphysical_params(design) -> list:
    """Parameter vectors that break each rule once (a sign rule: 0 and minus the default; a sum rule:
    its first right-hand parameter raised past the left-hand sum)."""
    p0 = list(design.vector_defaults)
    names = list(design.vector_names)
    out = []
    for r in design.rules:
        if r.is_sign:
            i = names.index(r.lhs[0])
            for v in ([0.0] if r.op == ">" else []) + [-abs(p0[i]) - 1.0]:
                out.append(p0[:i] + [v] + p0[i + 1:])
        elif r.rhs:
            i = names.index(r.rhs[0])
            v = sum(p0[names.index(n)] for n in r.lhs) - sum(p0[names.index(n)] for n in r.rhs[1:]) + 1.0
            out.append(p0[:i] + [v] + p0[i + 1:])
        else:  # a sum of several parameters against 0: make each of them negative
            p = list(p0)
            for n in r.lhs:
                p[names.index(n)] = -abs(p0[names.index(n)]) - 1.0
            out.append(p)
    for g in requirement_guards(design)[0]:  # a parameter vector where the proof does not hold
        i, p = names.index(g.name), list(p0)
        p[i] = g.sign * p0[names.index(g.other)] if g.other else 0.0
        out.append(p)
    return [p for p in out if not params_valid(design, p)]


def rule_edges(design, real: str) -> list:
    """For each rule a + b >= c (or >): a vector where a + b rounds onto c in the working precision but
    the sum Python computes does not (refused), and its twin on the other side of the edge (accepted)."""
    p0 = list(design.vector_defaults)
    names = list(design.vector_names)
    eps = EPS[real]
    out = []
    for r in design.rules:
        if len(r.lhs) != 2 or len(r.rhs) != 1:
            continue
        (a, b), c = (names.index(n) for n in r.lhs), names.index(r.rhs[0])
        for rhs in (1.0 + eps, 1.0):  # the j = (1, 0.75 eps, 1 + eps), and (1, 0.75 eps, 1)
            p = list(p0)
            p[a], p[b], p[c] = 1.0, 0.75 * eps, rhs
            out.append(p)
    return out


def _signed_magnitudes(rng, n):
    return 10.0 ** rng.uniform(-3, 2, n) * rng.choice([-1.0, 1.0], n)


def build_vectors(low: Lowered, real: str = "double", n_random: int = N_RANDOM, seed: int = 2017) -> list[Record]:
    """Every record for one design and precision (see the module docstring)."""
    d = low.design
    rng = np.random.default_rng(seed)
    nx, nxi = d.plant.nx, low.nxi
    recs: list[Record] = []
    p0 = list(d.vector_defaults)

    def all_kinds(x, xi, p, dt, note):
        for kind in ("C", "U", "S"):
            recs.append(_record(low, real, kind, x, xi, p, dt, note))

    for _ in range(n_random):
        all_kinds(_signed_magnitudes(rng, nx), _signed_magnitudes(rng, nxi), _random_params(d, rng),
                  10.0 ** rng.uniform(-4, -1), "random")
    all_kinds([0] * nx, [0] * nxi, p0, 1e-3, "zeros")
    for c in (0.5, -2.0, 1e-3, 1e2):
        all_kinds([0] * (nx - 1) + [c], [0] * nxi, p0, 1e-3, f"x on the {d.plant.state_names[-1]} axis")
        if nxi:
            all_kinds([0] * (nx - 1) + [c], [-c] + [0] * (nxi - 1), p0, 1e-3, "x on the last axis, xi[0] = -x[-1]")
    big = OVERFLOW_INPUT[real]
    all_kinds([big] * nx, [0] * nxi, p0, 1e-3, "overflow")
    if nxi:
        all_kinds([1] * nx, [big] * nxi, p0, 1e-3, "huge controller state")
    x1, xi1 = probe_state(nx), [0.05] * nxi
    for bad in (np.nan, np.inf, -np.inf):
        for i in range(nx):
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
    for rule in d.sampling_rules(low.method):  # either side of each rule's edge, and past it with bad parameters
        edge = rule.dt_max(dict(zip(d.vector_names, p0)))
        for f in (0.5, 0.999, 1.001, 2.0):
            recs.append(_record(low, real, "S", x1, xi1, p0, f * edge, f"dt at {f:g} of a sampling rule's edge"))
        for p in unphysical_params(d)[:1] + [[np.nan] * len(p0)]:
            recs.append(_record(low, real, "S", x1, xi1, p, 2.0 * edge, "dt past a sampling rule, bad parameters"))
    unphysical = unphysical_params(d)
    for p in unphysical:
        all_kinds(x1, xi1, p, 1e-3, "unphysical parameter")
    edges = rule_edges(d, real)
    for p in edges:
        all_kinds(x1, xi1, p, 1e-3, "parameters on the edge of a rule")
    _bad_pairs(recs, low, real, x1, xi1, p0, unphysical)
    for p in [_random_params(d, rng) for _ in range(20)] + unphysical + edges + [[np.nan] * len(p0)]:
        pr = list(_round(p, real))
        ok = params_valid(d, pr)
        recs.append(Record("P", CODE["OK"] if ok else CODE["ERR_PARAM"], pr, pr, [abs(v) for v in pr],
                           "params_set"))
    return recs


def _bad_pairs(recs, low, real, x1, xi1, p0, unphysical) -> None:
    """Every pair (and the triple, and all four) of bad inputs at once: the code must be the first in
    the documented order (x, dt, parameters, state), which `_record` computes from the contract."""
    bad_x = [np.nan] + list(x1[1:])
    bad_p = unphysical[0] if unphysical else [np.inf] + list(p0[1:])
    bad_xi = [np.inf] + list(xi1[1:]) if xi1 else None
    bad = {"x": ("x", bad_x), "dt": ("dt", -1e-3), "p": ("p", bad_p), "xi": ("xi", bad_xi)}
    keys = [k for k in ("x", "dt", "p", "xi") if k != "xi" or bad_xi is not None]
    for mask in range(1, 2 ** len(keys)):
        chosen = [k for i, k in enumerate(keys) if mask >> i & 1]
        if len(chosen) < 2:
            continue
        args = {"x": x1, "dt": 1e-3, "p": p0, "xi": xi1}
        args.update({k: bad[k][1] for k in chosen})
        note = "bad " + " and ".join(chosen)
        for kind in ("C", "U", "S") if "dt" not in chosen else ("S",):
            recs.append(_record(low, real, kind, args["x"], args["xi"], args["p"], args["dt"], note))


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

"""The claims of an NMPC design: the torque bound by construction (exact), the closed-loop time (numerical).

A registry like `design.ledger.CLAIMS`: id -> check. ``torque-bound`` is the
requirement (`rbsteer generate` refuses a design whose output map can exceed the
bound); ``closed-loop-time`` is measured by running the real-time iteration
(`design.rti`) on the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .claim import EXACT, FAILS, HOLDS, NUMERICAL, UNDECIDED, Claim

__all__ = ["NMPC_REGISTRY", "nmpc_claims", "torque_bound_claim", "closed_loop_time_claim", "SETTLE_TOL", "starts"]

#: |x| below which the body counts as at rest (rad/s), as `rbsteer simulate --tol`'s default.
SETTLE_TOL = 1e-3


@dataclass(frozen=True)
class NmpcClaimCheck:
    check: object
    statement: str
    explanation: str
    requirement: bool = False


def _homogeneous(expr, v, T) -> bool:
    """Every value and every relational side of the piecewise map is linear and homogeneous in (v, T)."""
    lam = sp.Symbol("lam", positive=True)
    parts = []
    for value, cond in expr.args if isinstance(expr, sp.Piecewise) else [(expr, sp.true)]:
        parts.append(value)
        parts += [side for rel in cond.atoms(sp.core.relational.Relational) for side in (rel.lhs, rel.rhs)]
    for e in parts:
        if not e.is_polynomial(v, T) or sp.Poly(e, v, T).total_degree() > 1:
            return False
        if sp.expand(e.subs({v: lam * v, T: lam * T}, simultaneous=True) - lam * e) != 0:
            return False
    return True


def torque_bound_claim(d) -> Claim:
    """|tau_i| <= tau_max for every value the QP may return, decided exactly on the output map.

    The output map (`design.nmpc.Nmpc.output`) is evaluated on SymPy symbols v_i (the QP's
    first input, any real) and T > 0 (tau_max), rewritten piecewise, and the sets
    {v : out > T} and {v : out < -T} solved exactly. A map that is piecewise linear and
    homogeneous in (v, T) is decided at T = 1 for every T > 0 (scaling preserves every
    relation); any other map is undecided.
    """
    statement = "every torque the controller outputs satisfies |tau_i| <= tau_max, whatever the QP returns"
    pl = d.plant
    T = sp.Symbol("tau_max", positive=True)
    v = [sp.Symbol(f"v{i + 1}", real=True) for i in range(pl.nu)]
    p = [sp.Symbol(n, positive=True) for n in pl.param_names] + [
        T if g.name == "tau_max" else sp.Symbol(g.name, positive=True) for g in d.gains]
    outs = d.output(v, p)
    found = []
    for i, (vi, out) in enumerate(zip(v, outs)):
        out = sp.sympify(out)
        if out.free_symbols - {vi, T}:
            return Claim(d.name, "torque-bound", "", statement, UNDECIDED, "",
                         f"output {pl.input_names[i]} = {out} depends on more than its own QP value and tau_max")
        pw = sp.piecewise_fold(out.rewrite(sp.Piecewise))
        if not _homogeneous(pw, vi, T):
            return Claim(d.name, "torque-bound", "", statement, UNDECIDED, "",
                         f"output {pl.input_names[i]} = {out} is not piecewise linear and homogeneous in "
                         f"({vi}, tau_max); the exact check needs that form")
        unit = pw.subs(T, 1)
        above = sp.solveset(unit - 1 > 0, vi, sp.S.Reals)
        below = sp.solveset(unit + 1 < 0, vi, sp.S.Reals)
        if not (above.is_empty and below.is_empty):
            found.append(f"{pl.input_names[i]} = {out} exceeds tau_max for {vi}/tau_max in "
                         f"{sp.Union(above, below)}")
    if found:
        return Claim(d.name, "torque-bound", "", statement, FAILS, "", "exact: " + "; ".join(found) + ".",
                     requirement=True, kind=EXACT)
    maps = ", ".join(f"{n} = {sp.sympify(o)}" for n, o in zip(pl.input_names, outs))
    return Claim(d.name, "torque-bound", "", statement, HOLDS, "",
                 f"exact: the output map {maps} is piecewise linear and homogeneous in (v, tau_max); at "
                 "tau_max = 1 the sets where it exceeds +-1 are empty (solveset over the reals), so "
                 "|tau_i| <= tau_max for every real v and every tau_max > 0.", requirement=True, kind=EXACT)


def starts(d) -> list:
    """The initial states the closed-loop claim is measured from: x0, x0 with x3 0.1 larger, x0 x 1.2, and
    x0 with x1's sign flipped: a neighbourhood of the design's start, not one point."""
    x0 = [float(v) for v in d.x0]
    up = list(x0)
    up[-1] += 0.1
    flip = [-x0[0]] + x0[1:]
    return [tuple(x0), tuple(up), tuple(1.2 * v for v in x0), tuple(flip)]


def closed_loop_time_claim(d) -> Claim:
    """The measured time to |x| < SETTLE_TOL from each of `starts`, at the sample period and torque bound."""
    from .rti import closed_loop, lower_nmpc

    g = d.default_gains
    xs = starts(d)
    statement = (f"from x0 = {xs[0]} and {len(xs) - 1} states near it, with |tau| <= {g['tau_max']:g} N m and a "
                 f"sample of {d.sample:g} s, |x| < {SETTLE_TOL:g} from t_s on, before t_final = {d.t_final:g} s")
    low = lower_nmpc(d)
    times, notes, failed = [], [], []
    for x0 in xs:
        run = closed_loop(low, x0, d.t_final)
        ts = run.settle_time(SETTLE_TOL)
        projected = sum(1 for v in run.viol[1:] if v > 1e-9)
        end = float(np.linalg.norm(run.x[-1]))
        notes.append(f"{x0}: " + (f"not settled, |x| = {end:.3g} at t_final" if ts is None else f"t_s = {ts:.4g} s")
                     + f" ({sum(run.taken)} QPs in {len(run.taken)} samples, peak |tau| = "
                       f"{float(abs(run.tau).max()):.6g} N m, {projected} QP answers after the first sample "
                       f"projected back onto their bounds, the worst by {max(run.viol[1:], default=0.0):.3g})")
        (failed if ts is None else times).append(ts)
    how = ("numerical: the real-time iteration (CasADi's virtual machine, bit-identical to the C) on the plant at "
           "its parameters, integrated by RK4 with 20 sub-steps per sample")
    evidence = f"{how}: " + "; ".join(notes) + "."
    if failed:
        return Claim(d.name, "closed-loop-time", "", statement, FAILS, "", evidence, kind=NUMERICAL)
    return Claim(d.name, "closed-loop-time", "", statement, HOLDS, "", evidence, kind=NUMERICAL,
                 figure=f"t_s = {times[0]:.4g} s from x0, at most {max(times):.4g} s")


NMPC_REGISTRY = {
    "torque-bound": NmpcClaimCheck(
        torque_bound_claim, "every output satisfies |tau_i| <= tau_max by construction",
        "The output is the QP's first input clipped to the bound: decided exactly on the output map, "
        "whatever the QP solver returns (its requirement).", requirement=True),
    "closed-loop-time": NmpcClaimCheck(
        closed_loop_time_claim, "|x| < 1e-3 from t_s on, measured in closed loop",
        "The real-time iteration run on the plant from the design's x0 and three states near it: the settling "
        "times, numerical evidence."),
}


def nmpc_claims(d) -> list[Claim]:
    """The NMPC design's claims, in the order of ``d.claims``; a check that raises is undecided."""
    out = []
    for cid in d.claims:
        entry = NMPC_REGISTRY[cid]
        try:
            claim = entry.check(d)
        except Exception as exc:  # a verdict, never a traceback
            claim = Claim(d.name, cid, "", entry.statement, UNDECIDED, "",
                          f"the check could not decide this design: {type(exc).__name__}: {exc}")
        claim.requirement = entry.requirement
        out.append(claim)
    return out

"""The claims of an NMPC design: the torque bound by construction (exact), the closed-loop time (numerical).

A registry like `design.ledger.CLAIMS`: id -> check. ``torque-bound`` is the
requirement (`rbsteer generate` refuses a design whose output map can exceed the
bound); ``closed-loop-time`` is measured by running the real-time iteration
(`design.rti`) on the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .claim import EXACT, FAILS, HOLDS, NUMERICAL, UNDECIDED, Claim

__all__ = ["NMPC_REGISTRY", "nmpc_claims", "torque_bound_claim", "closed_loop_time_claim", "SETTLE_TOL"]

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


def closed_loop_time_claim(d) -> Claim:
    """The measured time to |x| < SETTLE_TOL from the design's x0 at its sample period and torque bound."""
    from .rti import closed_loop, lower_nmpc

    g = d.default_gains
    statement = (f"from x0 = {tuple(d.x0)} with |tau| <= {g['tau_max']:g} N m and a sample of {d.sample:g} s, "
                 f"|x| < {SETTLE_TOL:g} from t_s on, before t_final = {d.t_final:g} s")
    run = closed_loop(lower_nmpc(d), d.x0, d.t_final)
    ts = run.settle_time(SETTLE_TOL)
    peak = float(abs(run.tau).max()) if len(run.tau) else 0.0
    qps = sum(run.taken)
    projected = sum(1 for v in run.viol[1:] if v > 1e-9)
    tail = (f"; {qps} QPs in {len(run.taken)} samples, peak |tau| = {peak:.6g} N m; after the first sample "
            f"{projected} QP answers were projected back onto their bounds (qrqp), the worst by "
            f"{max(run.viol[1:], default=0.0):.3g}")
    how = ("numerical: the real-time iteration (CasADi's virtual machine) on the plant at its parameters, "
           "integrated by RK4 with 20 sub-steps per sample")
    if ts is None:
        return Claim(d.name, "closed-loop-time", "", statement, FAILS, "",
                     f"{how}: |x| = {float(abs(run.x[-1]).max()):.3g} at t_final{tail}.", kind=NUMERICAL)
    return Claim(d.name, "closed-loop-time", "", statement, HOLDS, "", f"{how}: t_s = {ts:.4g} s{tail}.",
                 kind=NUMERICAL, figure=f"t_s = {ts:.4g} s")


NMPC_REGISTRY = {
    "torque-bound": NmpcClaimCheck(
        torque_bound_claim, "every output satisfies |tau_i| <= tau_max by construction",
        "The output is the QP's first input clipped to the bound: decided exactly on the output map, "
        "whatever the QP solver returns (its requirement).", requirement=True),
    "closed-loop-time": NmpcClaimCheck(
        closed_loop_time_claim, "|x| < 1e-3 from t_s on, measured in closed loop",
        "The real-time iteration run on the plant from the design's x0: the settling time, numerical evidence."),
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

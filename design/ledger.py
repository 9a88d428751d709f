"""The ledger: every claim of the selected designs, decided by the checks.

A design's own claims use the ids ``vdot`` (the requirement), ``v-positive``,
``convergence`` and ``larc``; the paper's claims come from `design.paper.claims`.
"""

from __future__ import annotations

import sympy as sp

from .checks.equilibria import branch_text, equilibria, invariant_subset, nonzero_x
from .checks.limits import linear_error_dynamics, state_limits
from .checks.lyapunov import identity, positivity, vdot_class
from .claim import FAILS, HOLDS, HOLDS_IF, UNDECIDED, Claim
from .plantcheck import coupling_in_inertia, plant_larc
from .symbolic import closed_loop

__all__ = ["conds_text", "design_claims", "fmt", "larc_claim", "plain", "verify"]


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
    return " and ".join(c if isinstance(c, str) else f"{fmt(c)} != 0" for c in conds)


def _names(vs) -> str:
    return ", ".join(v.name if isinstance(v, sp.Symbol) else str(v) for v in vs)


def vdot_claim(d, cl, eq="", statement=None, cid="vdot", requirement=True) -> Claim:
    """The claimed V-dot against the V-dot computed exactly from the closed loop."""
    res = identity(cl)
    cls = vdot_class(cl)
    statement = statement or f"V-dot = {fmt(cl.vdot_claimed_e)} along the closed loop, V = {fmt(cl.V_e)}"
    kind = _vdot_kind(cl, cls)
    if res.holds:
        verdict = HOLDS_IF if res.conditions else HOLDS
        evidence = (f"exact: expand(V-dot computed - V-dot claimed) = 0 in the state "
                    f"({_names(cl.s.state)}) with symbolic parameters. {kind}")
    else:
        verdict = FAILS
        evidence = f"residual V-dot computed - V-dot claimed = {fmt(res.residual)}. {kind}"
    return Claim(d.name, cid, eq, statement, verdict, conds_text(res.conditions), evidence,
                 math=[("\\dot V_{computed}", sp.factor(cl.vdot)), ("\\dot V_{claimed}", plain(cl.vdot_claimed_e)),
                       ("residual", res.residual)],
                 requirement=requirement)


def _vdot_kind(cl, cls) -> str:
    if cls.sign is None:
        return f"The claimed V-dot is not shown sign-definite ({cls.method})."
    in_e = (f"negative definite in ({_names(cls.present)})" if not cls.missing else
            f"negative semidefinite in the error coordinates: it does not depend on {_names(cls.missing)}")
    full = len(cl.s.e) == len(cl.s.state) and not cls.missing
    tail = "" if full else (f"; in the {len(cl.s.state)}-dimensional state it is only semidefinite "
                            f"(it vanishes on a set larger than the origin)")
    cond = f" (given {', '.join(cls.conditions)})" if cls.conditions else ""
    return f"The claimed V-dot is {in_e}{tail}{cond}."


def v_positive_claim(d, cl) -> Claim:
    pos, em = positivity(cl)
    statement = f"V = {fmt(cl.V_e)} is positive definite and radially unbounded in the state"
    zero = "; ".join(branch_text(b, cl.s.state) for b in em.zero_set)
    if pos.sign is None or pos.missing:
        return Claim(d.name, "v-positive", "", statement, UNDECIDED, "",
                     f"V not shown positive definite in ({_names(cl.s.e)}): {pos.method}")
    cond = " and ".join(pos.conditions)
    if em.global_diffeo:
        return Claim(d.name, "v-positive", "", statement, HOLDS_IF if cond else HOLDS, cond,
                     f"V is {pos.method} in ({_names(cl.s.e)}), and {em.note}: "
                     f"{', '.join(f'{k} = {fmt(v)}' for k, v in em.inverse.items())}.")
    return Claim(d.name, "v-positive", "", statement, FAILS, cond,
                 f"V is positive definite and radially unbounded only in the error coordinates "
                 f"({_names(cl.s.e)}); {em.note}, and V = 0 on {zero} in the state "
                 f"({_names(cl.s.state)}).")


def convergence_claim(d, cl, cid="convergence", eq="", statement=None) -> Claim:
    """x -> 0 from every initial state."""
    statement = statement or "x -> 0 as t -> infinity from every initial state"
    eqs = equilibria(cl)
    cls = vdot_class(cl)
    pos, em = positivity(cl)
    eq_text = "; ".join(branch_text(b, cl.s.state) for b in eqs)
    off = [b for b in eqs if nonzero_x(b, cl.s.x)]
    if cls.sign is not None:
        zero = [Ei for e, Ei in zip(cl.s.e, cl.error_map) if e in cls.present]
        inv = invariant_subset(cl, zero)
        las = "; ".join(branch_text(b, cl.s.state) for b in inv.branches)
    else:
        las = "not computed (V-dot not sign-definite)"
    if off:
        ev = (f"closed-loop equilibria: {eq_text}. Equilibria with x != 0 exist, arbitrarily close to "
              f"the origin, so x = 0 is not attractive. LaSalle: the largest invariant set in "
              f"{{V-dot = 0}} is {las}.")
        return Claim(d.name, cid, eq, statement, FAILS, "", ev)
    ok_v = pos.sign is not None and not pos.missing and em.global_diffeo
    ok_dot = cls.sign is not None and not cls.missing and em.global_diffeo
    conds = pos.conditions + cls.conditions + [f"{fmt(c)} != 0" for c in identity(cl).conditions]
    if ok_v and ok_dot and identity(cl).holds:
        ev = (f"V positive definite and radially unbounded in the state, V-dot = {fmt(cl.vdot_claimed_e)} "
              f"negative definite: global asymptotic stability (Lyapunov). Only equilibrium: {eq_text}.")
        return Claim(d.name, cid, eq, statement, HOLDS_IF if conds else HOLDS, " and ".join(conds), ev)
    return Claim(d.name, cid, eq, statement, UNDECIDED, "",
                 f"equilibria: {eq_text}; LaSalle set: {las}; boundedness not established.")


def larc_claim(design_name, plant, cid="larc", eq="", statement=None) -> Claim:
    """LARC for the plant: the bracket search, its determinant, and the degenerate bodies."""
    res = plant_larc(plant)
    statement = statement or "the brackets of {f, g1, g2} span R^3 at every x (LARC)"
    span = ", ".join(res.spanning)
    ev = (f"convention [f, g] = (dg/dx) f - (df/dx) g; breadth-first search to depth 3 found "
          f"{len(res.brackets)} distinct nonzero brackets")
    if res.holds is None:
        cond = " and ".join(f"{fmt(c)} != 0" + (f" ({coupling_in_inertia(c)})" if coupling_in_inertia(c) else "")
                            for c in res.condition)
        deg = "; ".join(f"with {fmt(f)} = 0 the rank drops at {r.drop_set}" for f, r in res.degenerate.items())
        ev += f"; spanning set {{{span}}} with det = {fmt(res.determinant)}: the rank drops {res.drop_set}; {deg}."
        return Claim(design_name, cid, eq, statement, HOLDS_IF, cond, ev,
                     math=[("\\det", res.determinant)])
    if res.holds:
        ev += f"; spanning set {{{span}}} with det = {fmt(res.determinant)}, nonzero at every x."
        return Claim(design_name, cid, eq, statement, HOLDS, "", ev, math=[("\\det", res.determinant)])
    ev += f"; the rank is below 3 at: {res.drop_set}."
    return Claim(design_name, cid, eq, statement, FAILS, "", ev)


def design_claims(d) -> list[Claim]:
    """The design's own claims, in the order of ``d.claims``."""
    cl = closed_loop(d)
    out = []
    for cid in d.claims:
        if cid == "vdot":
            out.append(vdot_claim(d, cl))
        elif cid == "v-positive":
            out.append(v_positive_claim(d, cl))
        elif cid == "convergence":
            claim = convergence_claim(d, cl)
            led = linear_error_dynamics(cl)
            if led is not None and led.hurwitz:
                lim = state_limits(cl, led)
                if lim:
                    claim.evidence += " Exact limits (linear Hurwitz error dynamics): " + "; ".join(
                        f"{L.state}(inf) = {fmt(L.limit)}" for L in lim) + "."
            out.append(claim)
        elif cid == "larc":
            out.append(larc_claim(d.name, d.plant))
    return out


def verify(designs) -> list[Claim]:
    """Every claim of ``designs``: the paper's (once, if a paper design is among them) and each design's own."""
    from .paper.claims import paper_claims, plant_claims

    out = []
    if any(d.paper for d in designs):
        out += plant_claims()
    for d in designs:
        if d.paper:
            out += paper_claims(d)
        out += design_claims(d)
    return out

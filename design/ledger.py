"""A design's own claims: one registry {claim id: check}, and the checks that decide them.

A design claims ids from `CLAIMS` (``vdot``, the requirement, ``v-positive``,
``convergence``, ``larc``, ``dt-rule``, ...); adding a claim is one entry: its check and its
explanation. A check that cannot decide a design gives the verdict
``undecided`` with the reason, never an exception. The paper's claims live in
`design.paper.claims`; `design.verify` collects both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from .checks.dt_rules import known_dt_rules
from .checks.equilibria import TRIG_UNSOLVED, branch_text, equilibria, invariant_subset, nonzero_x
from .checks.limits import linear_error_dynamics, state_limits
from .checks.lyapunov import identity, positivity, vdot_class
from .checks.saturation import numeric_values
from .checks.ultimate import ultimate_bound
from .claim import FAILS, HOLDS, HOLDS_IF, UNDECIDED, Claim, decided
from .claim import reason as _reason
from .operating import sampled_claim, saturation_claim
from .plantcheck import condition_in_params, plant_larc
from .symbolic import closed_loop
from .text import conds_text, fmt, plain
from .text import names as _names

__all__ = ["CLAIMS", "DT_RULE_STATEMENT", "ClaimCheck", "convergence_claim", "decide", "design_claims",
           "dt_rule_claim", "larc_claim", "v_positive_claim", "vdot_claim"]


def vdot_claim(d, cl, eq="", statement=None, cid="vdot", requirement=True) -> Claim:
    """The claimed V-dot against the V-dot computed exactly from the closed loop."""
    res = identity(cl)
    statement = statement or f"V-dot = {fmt(cl.vdot_claimed_e)} along the closed loop, V = {fmt(cl.V_e)}"
    try:
        sign_note = _vdot_kind(cl, vdot_class(cl))
    except Exception as exc:  # the sign classification is a note; it must not cost the verdict
        sign_note = f"The claimed V-dot's sign was not classified ({_reason(exc)})."
    cond = " and ".join(c for c in (conds_text(res.conditions), " and ".join(res.domain)) if c)
    if not res.decided:
        return Claim(d.name, cid, eq, statement, UNDECIDED, cond, f"{res.method}. {sign_note}",
                     requirement=requirement)
    if res.holds:
        verdict = HOLDS_IF if cond else HOLDS
        via = f", {res.via}" if res.via else ""
        how = (f"{res.method} in the state ({_names(cl.s.state)}) with symbolic parameters" if res.method else
               f"exact: expand(V-dot computed - V-dot claimed) = 0 in the state ({_names(cl.s.state)}) "
               "with symbolic parameters")
        evidence = f"{how}{via}. {sign_note}"
    else:
        verdict = FAILS
        found = f"{res.method}; " if res.method else ""
        evidence = (f"{res.via}. {sign_note}" if res.via else
                    f"{found}residual V-dot computed - V-dot claimed = {fmt(res.residual)}. {sign_note}")
    try:
        computed = sp.factor(cl.vdot)
    except Exception:  # factor gives up on some transcendental forms; the report shows it unfactored
        computed = cl.vdot
    return Claim(d.name, cid, eq, statement, verdict, cond if res.holds or not res.decided else "", evidence,
                 math=[("\\dot V_{computed}", computed), ("\\dot V_{claimed}", plain(cl.vdot_claimed_e)),
                       ("residual", res.residual)],
                 requirement=requirement, kind=res.kind)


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


def _target_off_origin(cl, em) -> str:
    """Where e = 0 puts the plant state, when that is not x = 0 (a set point); '' otherwise."""
    if not em.global_diffeo:
        return ""
    at = {v: sp.simplify(em.inverse[v].xreplace({e: 0 for e in cl.s.e})) for v in cl.s.x if v in em.inverse}
    off = {v: w for v, w in at.items() if w != 0}
    return ", ".join(f"{v} = {fmt(w)}" for v, w in off.items())


def v_positive_claim(d, cl) -> Claim:
    pos, em = positivity(cl)
    statement = f"V = {fmt(cl.V_e)} is positive definite and radially unbounded in the state"
    zero = "; ".join(branch_text(b, cl.s.state) for b in em.zero_set)
    if pos.sign is None or pos.missing:
        return Claim(d.name, "v-positive", "", statement, UNDECIDED, "",
                     f"V not shown positive definite in ({_names(cl.s.e)}): {pos.method}")
    cond = " and ".join(pos.conditions)
    off = _target_off_origin(cl, em)
    if em.global_diffeo and off:
        return Claim(d.name, "v-positive", "", statement, FAILS, cond,
                     f"V is {pos.method} in ({_names(cl.s.e)}), but it vanishes at e = 0, where "
                     f"{off}: positive definite about that point, not about x = 0.")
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
    eq_text = TRIG_UNSOLVED if eqs is None else "; ".join(branch_text(b, cl.s.state) for b in eqs)
    off = [b for b in eqs or () if nonzero_x(b, cl.s.x)]
    if cls.sign is not None:
        zero = [Ei for e, Ei in zip(cl.s.e, cl.error_map) if e in cls.present]
        inv = invariant_subset(cl, zero)
        las = "; ".join(branch_text(b, cl.s.state) for b in inv.branches)
    else:
        las = "not computed (V-dot not sign-definite)"
    ok_v = pos.sign is not None and not pos.missing and em.global_diffeo
    ok_dot = cls.sign is not None and not cls.missing and em.global_diffeo
    ident = identity(cl)
    conds = pos.conditions + cls.conditions + [f"{fmt(c)} != 0" for c in ident.conditions]
    target = _target_off_origin(cl, em)
    if ok_v and ok_dot and ident.holds and target:
        ev = (f"V and V-dot = {fmt(cl.vdot_claimed_e)} are definite in the error coordinates, so the state "
              f"converges to where e = 0: {target}, not x = 0.")
        return Claim(d.name, cid, eq, statement, FAILS, "", ev)
    if ok_v and ok_dot and ident.holds:
        at_zero = [b for b in eqs or () if not nonzero_x(b, cl.s.x)]
        only = "; ".join(branch_text(b, cl.s.state) for b in at_zero) or "the origin"
        extra = (f" The solve over free symbols also returns {len(off)} branch(es) with x != 0; V-dot < 0 away "
                 "from the origin rules them out, so none is real for a valid plant." if off else "")
        ev = (f"V positive definite and radially unbounded in the state, V-dot = {fmt(cl.vdot_claimed_e)} "
              f"negative definite: global asymptotic stability (Lyapunov). Only equilibrium: {only}.{extra}")
        return Claim(d.name, cid, eq, statement, HOLDS_IF if conds else HOLDS, " and ".join(conds), ev)
    if eqs is not None and not off and ok_v and pos.radially_unbounded and cls.sign is not None and cls.missing \
            and ident.holds and not target:
        lasalle = _lasalle(d, cl, cid, eq, statement, inv, las, cls, pos, conds + list(ident.domain))
        if lasalle is not None:
            return lasalle
    if off:
        near = any(set(cl.s.state) - set(b) and all(sp.sympify(b.get(v, v)).xreplace(
            {w: 0 for w in cl.s.state}) == 0 for v in cl.s.x) for b in off)
        where = (", arbitrarily close to the origin, so x = 0 is not even locally attractive" if near else
                 ", so x = 0 is not globally attractive")
        ev = (f"closed-loop equilibria: {eq_text}. Equilibria with x != 0 exist{where}. LaSalle: the largest "
              f"invariant set in {{V-dot = 0}} is {las}.")
        return Claim(d.name, cid, eq, statement, FAILS, "", ev)
    why = "the equilibria decide it, and they are not solved" if eqs is None else "boundedness not established"
    return Claim(d.name, cid, eq, statement, UNDECIDED, "", f"equilibria: {eq_text}; LaSalle set: {las}; {why}.")


def _real_branch(branch: dict, state) -> bool:
    """Every point of the branch is real for real free variables: each solved variable a polynomial, with real
    coefficients, of the free ones and the parameters (no root, no I)."""
    free = [v for v in state if v not in branch]
    return all(sp.sympify(e).is_polynomial(*free) and not sp.sympify(e).has(sp.I) for e in branch.values())


def _lasalle(d, cl, cid, eq, statement, inv, las, cls, pos, conds) -> Claim | None:
    """Convergence from what is proved: V positive definite and radially unbounded in the state, V-dot <= 0
    (semidefinite: zero exactly where its variables are, by its form). Then every sublevel set of V is bounded
    and forward invariant, so every trajectory is bounded, and by LaSalle's invariance principle it converges to
    the largest invariant set in {V-dot = 0} (``inv``, exact for this form). x -> 0 when every branch of that set
    has x = 0; it fails when the state is x alone and the set holds real points with x != 0 (on them V-dot = 0,
    so V keeps its positive value and x never reaches 0); otherwise None (undecided by this argument)."""
    from .checks.transcendental import is_rational

    if not inv.branches or not all(is_rational(f) for f in cl.field):
        return None  # SymPy's solve is complete for rational fields only (sin(2 x) = 2 sin x: it returns 0 alone)
    where = f"{{{', '.join(fmt(v) for v in cls.present)} = 0}}"
    argument = (f"V is positive definite and radially unbounded in the state ({pos.method}) and V-dot = "
                f"{fmt(cl.vdot_claimed_e)} <= 0 ({cls.method}; zero exactly on {where}): every sublevel set of V "
                "is bounded and forward invariant, so every trajectory is bounded, and by LaSalle's invariance "
                f"principle it converges to the largest invariant set in {{V-dot = 0}}, which is {las}")
    if all(not nonzero_x(b, cl.s.x) for b in inv.branches):
        return Claim(d.name, cid, eq, statement, HOLDS_IF if conds else HOLDS, " and ".join(conds),
                     argument + ": x = 0 on it, so x -> 0 from every initial state.")
    if not cl.s.xi and any(nonzero_x(b, cl.s.x) and _real_branch(b, cl.s.state) for b in inv.branches):
        return Claim(d.name, cid, eq, statement, FAILS, " and ".join(conds),
                     argument + ", which holds real states x != 0: V-dot = 0 along the trajectories in it, so V "
                     "keeps its positive value and x never reaches 0 from them.")
    return None


def larc_claim(design_name, plant, cid="larc", eq="", statement=None) -> Claim:
    """LARC for the plant: the bracket search, its determinant, and the degenerate bodies."""
    res = plant_larc(plant)
    fields = ", ".join(["f"] + [f"g{k + 1}" for k in range(plant.nu)])
    statement = statement or f"the brackets of {{{fields}}} span R^{plant.nx} at every x (LARC)"
    span = ", ".join(res.spanning)
    deep = max((b.depth for b in res.brackets), default=1)
    ev = (f"convention [f, g] = (dg/dx) f - (df/dx) g; breadth-first search to depth {max(deep, 3)} found "
          f"{len(res.brackets)} distinct nonzero brackets")
    if not res.decided:
        return Claim(design_name, cid, eq, statement, UNDECIDED, "", ev + f"; {res.drop_set}.")
    if res.holds is None:
        cond = " and ".join(f"{fmt(c)} != 0" + (f" ({condition_in_params(plant, c)})"
                                                if condition_in_params(plant, c) else "")
                            for c in res.condition)
        deg = "; ".join(f"with {fmt(f)} = 0 the rank drops at {r.drop_set}" for f, r in res.degenerate.items())
        ev += f"; spanning set {{{span}}} with det = {fmt(res.determinant)}: the rank drops {res.drop_set}; {deg}."
        return Claim(design_name, cid, eq, statement, HOLDS_IF, cond, ev,
                     math=[("\\det", res.determinant)])
    if res.holds:
        ev += f"; spanning set {{{span}}} with det = {fmt(res.determinant)}, nonzero at every x."
        return Claim(design_name, cid, eq, statement, HOLDS, "", ev, math=[("\\det", res.determinant)])
    ev += f"; the rank is below {plant.nx} at: {res.drop_set}."
    return Claim(design_name, cid, eq, statement, FAILS, "", ev)


def _convergence(d, cl) -> Claim:
    claim = convergence_claim(d, cl)
    try:
        led = linear_error_dynamics(cl)
        lim = state_limits(cl, led) if led is not None and led.hurwitz else []
    except Exception as exc:  # the exact limits are extra evidence, not the verdict
        claim.evidence += f" Exact limits not computed ({_reason(exc)})."
        return claim
    if lim:
        claim.evidence += " Exact limits (linear Hurwitz error dynamics): " + "; ".join(
            f"{L.state}(inf) = {fmt(L.limit)}" for L in lim) + "."
    return claim


@dataclass(frozen=True)
class ClaimCheck:
    """One registry entry: the check ``(design, closed_loop) -> Claim``, its statement, its explanation.

    ``default``: whether a design that does not list its claims makes this one.
    """

    check: Callable
    statement: str
    explanation: str
    requirement: bool = False
    default: bool = True


def _ultimate(d, cl) -> Claim:
    res = ultimate_bound(cl.V_e, cl.vdot_claimed_e, cl.s.e)
    statement = "V is uniformly ultimately bounded: V-dot <= -2 lam V + beta, so limsup V <= beta / (2 lam)"
    if res.holds is None:
        return Claim(d.name, "ultimate-bound", "", statement, UNDECIDED, "", f"form not recognised: {res.method}.")
    if not res.holds:
        why = (f"the claimed V-dot = {fmt(cl.vdot_claimed_e)} does not decrease in {_names(res.missing)}: "
               "no lam > 0 bounds it by -2 lam V + beta, and V may grow along those coordinates"
               if res.missing else res.method)
        return Claim(d.name, "ultimate-bound", "", statement, FAILS, "", why + ".")
    ident = identity(cl)
    verdict = HOLDS if ident.holds else UNDECIDED
    at = sp.nsimplify(res.bound.xreplace(numeric_values(cl)))
    return Claim(d.name, "ultimate-bound", "", statement, verdict, "",
                 f"exact: {res.method}: V-dot + 2 lam V - beta is minus a sum of squares with lam = {fmt(res.lam)}, "
                 f"beta = {fmt(res.beta)}; so V(t) <= max(V(0), beta/(2 lam)) and limsup V <= {fmt(res.bound)}, "
                 f"= {fmt(at)} = {float(at):.4g} at the plant's values and the default gains"
                 + ("" if ident.holds else "; but the claimed V-dot is not shown to be the closed loop's") + ".",
                 figure=f"limsup V <= {float(at):.4g}")


DT_RULE_STATEMENT = ("run every dt with the input held, rest is unstable when dt breaks the stated rule, "
                     "and step refuses such a dt (RBSTEER_ERR_DT)")


def dt_rule_claim(d) -> Claim:
    """The rules on dt from the sampled loop's linearisation at rest (`design.checks.dt_rules`), exact."""
    res = known_dt_rules(d)  # the controller states advanced by rk4, as the committed C advances them
    if res.reason:
        return Claim(d.name, "dt-rule", "", DT_RULE_STATEMENT, UNDECIDED, "", f"{res.reason}.")
    how = res.how
    if res.unstable:
        return Claim(d.name, "dt-rule", "", DT_RULE_STATEMENT, FAILS, "", f"{how}; {res.unstable}.")
    values = dict(zip(d.vector_names, d.vector_defaults))
    rules = "; ".join(f"{r.edge} (written {r.text()}; {r.dt_max(values):.4g} s at the defaults)" for r in res.rules)
    if d.xi_names:
        tail = (f". Past an edge a root leaves the unit circle and rest is an unstable fixed point of the sampled "
                "map, so the rules are necessary (an edge that is not a single-precision number is written as the "
                f"one just below it: a rule refuses at most a float ulp of stable dt below its edge): {rules}. Not "
                "sufficient: the factors z - 1 (the neutral axis, the family of rest states) are eigenvalues 1, on "
                "which the linearisation decides nothing"
                if res.rules else ". No factor bounds dt: the linearisation gives no rule")
    else:
        tail = (f". Each real eigenvalue -r < 0 is 1 - dt r of the sampled map, below -1 when dt r > 2, so the "
                f"rules are necessary: {rules}. Not sufficient: a zero eigenvalue is an eigenvalue 1 of the map, "
                "on which the linearisation decides nothing" if res.rules else
                ". Every eigenvalue is 0: the linearisation gives no rule")
    figure = "; ".join(r.edge for r in res.rules) or "no rule"
    return Claim(d.name, "dt-rule", "", DT_RULE_STATEMENT, HOLDS, "", how + tail + ".", figure=figure)


#: The claim registry: id -> check. ``vdot`` is the requirement every design makes.
CLAIMS = {
    "vdot": ClaimCheck(
        lambda d, cl: vdot_claim(d, cl),
        "the claimed V-dot is an exact identity of the closed loop",
        "The design's claimed V-dot is an exact identity of its closed loop (its requirement).",
        requirement=True),
    "v-positive": ClaimCheck(
        v_positive_claim,
        "V is positive definite and radially unbounded in the state",
        "Positive definite in the state only when the error coordinates are a change of coordinates "
        "of the whole state; the paper's designs have one error coordinate too few."),
    "convergence": ClaimCheck(
        _convergence,
        "x -> 0 as t -> infinity from every initial state",
        "Decided by Lyapunov's theorem where V and V-dot are definite in the state, and refuted "
        "by equilibria with x != 0 where they are not."),
    "larc": ClaimCheck(
        lambda d, cl: larc_claim(d.name, d.plant),
        "the Lie brackets of the plant's fields span the state space at every x (LARC)",
        "The design's plant, checked like P2."),
    "saturation-region": ClaimCheck(
        saturation_claim,
        "on {V <= c*} every input stays within its bound (the region of guaranteed behaviour)",
        "Under input bounds the V-dot proof holds unchanged on the largest level set of V where no input "
        "saturates; c* is certified from below by interval arithmetic. It needs V positive definite in the "
        "state: the paper's V is not, so no bounded region follows from it."),
    "sampled": ClaimCheck(
        sampled_claim,
        "run every dt with the input held, V decreases and the loop converges up to the stated dt",
        "The C runs the law every dt with the torque held: the largest dt for which V still decreases "
        "between samples and the loop still converges, found by simulation (numerical evidence)."),
    "dt-rule": ClaimCheck(
        lambda d, cl: dt_rule_claim(d),
        DT_RULE_STATEMENT,
        "The sampled loop's Jacobian at rest, where the plant has no linear drift: I + dt J for a static law "
        "(each real eigenvalue -r of J gives dt r < 2), and with controller states the map of the held input "
        "and the integrator's step on the update (each factor of its characteristic polynomial in dt r gives "
        "dt r < h*, its stability edge). Past a rule rest is unstable; step refuses such a dt.",
        default=False),
    "ultimate-bound": ClaimCheck(
        _ultimate,
        "V is uniformly ultimately bounded: V-dot <= -2 lam V + beta",
        "A V-dot with a constant forcing term (sigma-modification) still bounds V, hence every estimate, "
        "ultimately; proved by completing the square. Claimed only by designs that list it.",
        default=False),
}


def decide(cid: str, d, cl=None) -> Claim:
    """Claim ``cid`` of design ``d`` decided; ``undecided`` with the reason if its check cannot decide it."""
    entry = CLAIMS[cid]
    claim = decided(lambda: entry.check(d, cl if cl is not None else closed_loop(d)), d.name, cid, "",
                    entry.statement)
    claim.requirement = entry.requirement
    return claim


def design_claims(d) -> list[Claim]:
    """The design's own claims, in the order of ``d.claims``, as its kind decides them
    (`design.kind.ControllerKind.decide_claims`)."""
    return d.decide_claims()

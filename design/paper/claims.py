"""The paper's claims decided: brackets, LARC, set points, every printed V-dot, closed loops, limits."""

from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

from ..checks.boundedness import l2_boundedness
from ..checks.lie import lie_bracket
from ..checks.limits import linear_error_dynamics, state_limits
from ..checks.lyapunov import rational_identity
from ..checks.setpoints import holdable_set, translated_drift
from ..claim import FAILS, HOLDS, HOLDS_IF, UNDECIDED, Claim, decided, reason
from ..ledger import convergence_claim, larc_claim, vdot_claim
from ..plant import exact
from ..plantcheck import generators, plant_bad_brackets, plant_symbols
from ..rigid_body import COUPLING_NAMES, DEFAULT_INERTIA, coupling, rigid_body
from ..symbolic import closed_loop
from ..text import fmt
from .printed import BRACKETS, CLOSED_LOOPS, G2_EQ1, G2_EQ2, STATEMENTS, STEPS

__all__ = ["namespace", "paper_claims", "plant_claims"]

PAPER = "paper"
#: The paper's figure initial state, used for the numerical counterexample.
X0_FIG = (sp.Rational(1, 2),) * 3


def _claim(design, cid, verdict, evidence, condition="", math=()):
    eq, st = STATEMENTS[cid]
    return Claim(design, cid, eq, st, verdict, condition, evidence, list(math))


def plant_claims() -> list[Claim]:
    """Claims of sections 2-3 of the paper, about the plant: eq1-g2, P1, brackets, P2, setpoint-wlog."""
    body = rigid_body()
    x, p = plant_symbols(body)
    J = tuple(p[n] for n in COUPLING_NAMES)
    gen = generators(body, x, p)
    f, g1, g2 = gen["f"], gen["g1"], gen["g2"]
    out = []
    out.append(_claim(
        PAPER, "eq1-g2", FAILS if tuple(G2_EQ1) != tuple(G2_EQ2) else HOLDS,
        f"g2 = {G2_EQ1} in eq. (1) but {G2_EQ2} in eq. (2); with eq. (1)'s g2, x3' = J12 x1 x2 + u2, "
        "contradicting eq. (3c) x3' = J12 x1 x2 and the physics (no torque about axis 3). "
        "rbsteer uses eq. (2)."))
    rank = sp.Matrix.hstack(g1, g2).rank()
    out.append(_claim(PAPER, "P1", HOLDS if rank == 2 else FAILS,
                      f"rank [g1 g2] = {rank} at every x (the input fields are constant)"))
    computed = {"g3": lie_bracket(f, g1, x), "g4": lie_bracket(f, g2, x)}
    computed["g5"] = lie_bracket(f, computed["g4"], x)
    for name in ("g3", "g4", "g5"):
        definition, printed = BRACKETS[name]
        pv = sp.Matrix(printed(x, J))
        ok = (computed[name] - pv).applyfunc(sp.expand).is_zero_matrix
        ev = f"convention [f, g] = (dg/dx) f - (df/dx) g: {definition} = {fmt(list(computed[name]))}"
        if not ok:
            ev += f", printed {fmt(list(pv))}"
            others = {"[g1, g4]": lie_bracket(g1, computed["g4"], x), "[g2, g3]": lie_bracket(g2, computed["g3"], x)}
            same = [k for k, v in others.items() if (v - pv).applyfunc(sp.expand).is_zero_matrix]
            if same:
                ev += f"; the printed vector is {' = '.join(same)}, not {definition}"
        out.append(_claim(PAPER, f"bracket-{name}", HOLDS if ok else FAILS, ev,
                          math=[(definition, computed[name])]))
    p2 = larc_claim(PAPER, body, cid="P2", eq=STATEMENTS["P2"][0], statement=STATEMENTS["P2"][1])
    own = sp.expand(sp.Matrix.hstack(g1, g2, computed["g5"]).det())
    printed_g5 = sp.expand(sp.Matrix.hstack(g1, g2, sp.Matrix(BRACKETS["g5"][1](x, J))).det())
    p2.evidence += (f" The paper's set {{g1, g2, g5}} with g5 = [f, g4] as defined: det = {fmt(own)}"
                    f"{' (never spans)' if own == 0 else ''}; with the printed vector (0, 0, -J12): "
                    f"det = {fmt(printed_g5)}.")
    out.append(p2)
    bad = plant_bad_brackets(body)
    out.append(Claim(
        PAPER, "sussmann-bad-brackets", "(2)",
        "(rbsteer's check, not printed) Sussmann's sufficient condition for small-time local "
        "controllability at x = 0, bad brackets to depth 3",
        HOLDS if all(z for _, z in bad) else FAILS, "",
        "bad brackets (odd in f, even in each g): " + "; ".join(
            f"{b.label} = {fmt(list(b.vector))}, {'vanishes' if z else 'does not vanish'} at 0" for b, z in bad)))
    hold = holdable_set(f, [g1, g2], x)
    a = sp.symbols("a1:4", real=True)
    tr = translated_drift(f, x, a)
    extra = (tr - f).applyfunc(sp.expand)
    out.append(_claim(
        PAPER, "setpoint-wlog", FAILS if hold.conditions or not extra.is_zero_matrix else HOLDS,
        f"x_des is an equilibrium for some u only if {' and '.join(f'{fmt(c)} = 0' for c in hold.conditions)}; "
        f"translating xi = x - a changes the drift by {fmt(list(extra))}, so the translated system is not "
        f"of the form (2) and x_des = (a1, a2, a3) with J12 a1 a2 != 0 cannot be held at all",
        condition="", math=[("f(\\xi + a) - f(\\xi)", extra)]))
    return out


def namespace(cl, case: str, stage: str) -> SimpleNamespace:
    """The paper's symbols and definitions at a stage of the derivation (see printed.STEPS)."""
    s = cl.s
    x1, x2, x3 = s.x
    eta, tt = s.xi[0], s.xi[1]
    n = SimpleNamespace(x1=x1, x2=x2, x3=x3, eta=eta, tt=tt)
    for k, v in s.params.items():
        setattr(n, k, v)
    n.alpha1 = sp.Symbol("alpha1", real=True) if stage == "a1" else -x1
    n.z1 = x2 - n.alpha1
    n.alpha2 = sp.Symbol("alpha2", real=True) if stage in ("a1", "a2") else -2 * n.z1 - eta
    n.z2 = x3 - n.alpha2
    free = stage != "final"
    laws = dict(zip(s.xi, cl.xi_dot))
    rates = {v: (sp.Symbol(f"{v}_dot", real=True) if free else laws[v]) for v in s.xi}
    n.eta_dot, n.tt_dot = rates[eta], rates[tt]
    if case == "adaptive":
        Jh = s.xi[2:]
        n.J23h, n.J31h, n.J12h = Jh
        n.J23t, n.J31t, n.J12t = (s.params[k] - h for k, h in zip(("J23", "J31", "J12"), Jh))
        n.J23h_dot, n.J31h_dot, n.J12h_dot = (rates[h] for h in Jh)
        n.J23t_dot, n.J31t_dot, n.J12t_dot = (-rates[h] for h in Jh)
    n.rates = rates
    n.V0 = x1**2 / 2
    n.V1 = n.V0 + n.z1**2 / 2
    n.V2 = n.V1 + n.z2**2 / 2 + tt**2 / 2
    if case == "adaptive":
        n.V2 += (n.J23t**2 + n.J31t**2 + n.J12t**2) / 2
    return n


def _time_derivative(cl, expr, rates):
    field = list(cl.field[:3]) + [rates[v] for v in cl.s.xi]
    return sum((sp.diff(expr, v) * fv for v, fv in zip(cl.s.state, field)), sp.Integer(0))


def _steps_claim(d, cl, case):
    rows, math, all_ok = [], [], True
    for eq, vname, printed, stage in STEPS[case]:
        n = namespace(cl, case, stage)
        true = _time_derivative(cl, getattr(n, vname), n.rates)
        res = rational_identity(true, printed(n))
        all_ok &= res.holds
        rows.append(f"{eq} {vname}-dot: " + ("identity" if res.holds else f"residual {fmt(sp.factor(res.residual))}"))
        if not res.holds:
            math.append((f"{eq}\\ residual", sp.factor(res.residual)))
    ev = ("each printed V-dot against the derivative of its V along the system at that stage (virtual "
          "controls and update rates not yet chosen are free symbols, *_dot for rates): " + "; ".join(rows))
    return _claim(d.name, f"{case}-vdot-steps", HOLDS if all_ok else FAILS, ev, math=math)


def _closed_loop_claim(d, cl, case):
    eq, rows = CLOSED_LOOPS[case]
    n = namespace(cl, case, "final")
    defs = {"x1": n.x1, "z1": n.z1, "z2": n.z2}
    out, ok = [], True
    for var, printed in rows.items():
        res = rational_identity(cl.lie_derivative(defs[var]), printed(n))
        ok &= res.holds
        out.append(f"{var}' " + ("matches" if res.holds else f"differs by {fmt(res.residual)}"))
    tt_rate = rational_identity(cl.lie_derivative(n.tt), -n.z1 - 2 * n.z2 - n.tt)
    out.append("theta_tilde' = -z1 - 2 z2 - theta_tilde " + ("matches" if tt_rate.holds else "differs"))
    return _claim(d.name, f"{case}-closed-loop", HOLDS if ok else FAILS,
                  f"each printed rate against the closed loop, expanded exactly: {'; '.join(out)}")


def _known_limits(cl):
    led = linear_error_dynamics(cl)
    if led is None or not led.hurwitz:
        return ""
    s = cl.s
    parts = []
    J12_default = coupling(*exact(DEFAULT_INERTIA))[2]
    for L in state_limits(cl, led):
        point = dict(zip(s.x, X0_FIG))
        point.update({v: 0 for v in s.xi})
        point.update({s.params["J12"]: J12_default})
        value = L.limit.xreplace(point)
        frees = sorted((L.limit.free_symbols & set(s.xi)), key=str)
        indep = "" if frees else f" (independent of {', '.join(f'{v}(0)' for v in s.xi)}: no choice of theta_ss helps)"
        conserved = sp.expand(cl.lie_derivative(L.limit)) == 0
        parts.append(
            f"the error dynamics are linear and Hurwitz (A^T P + P A = -I has P > 0), and {L.state}' = "
            f"{fmt(L.rate_in_e)} in the error variables, so by the Lyapunov equation {L.state}(inf) = "
            f"{fmt(L.limit)} with the state at t = 0{indep}; {fmt(L.limit)} is a conserved quantity of "
            f"the closed loop ({'its derivative expands to 0' if conserved else 'NOT confirmed'}); "
            f"at x0 = (0.5, 0.5, 0.5), eta(0) = theta_tilde(0) = 0 and inertia "
            f"diag{DEFAULT_INERTIA} (J12 = {J12_default}): {L.state}(inf) = {value} = {float(value):.6g} rad/s, "
            f"not 0")
    return "; ".join(parts)


def _vdot_claim(d, cl, case):
    eq, st = STATEMENTS[f"{case}-vdot"]
    return vdot_claim(d, cl, eq=eq, statement=st, cid=f"{case}-vdot", requirement=False)


def _convergence_claim(d, cl, case):
    eq, st = STATEMENTS[f"{case}-convergence"]
    conv = convergence_claim(d, cl, cid=f"{case}-convergence", eq=eq, statement=st)
    try:
        extra = _known_limits(cl)
    except Exception as exc:  # the exact limit is extra evidence, not the verdict (as design.ledger's)
        conv.evidence += f" Exact limit not computed ({reason(exc)})."
    else:
        if extra:
            conv.evidence += " Exact limit: " + extra + "."
    conv.evidence += (" theta_ss is 'the steady state value of theta_hat', so theta_hat -> theta_ss is assumed, "
                      "not shown; with eta = theta_hat - theta_ss the printed x3 = z2 - 2 z1 - eta -> 0 needs "
                      "eta -> 0, which the equilibria above contradict.")
    return conv


def _bounded_claim(d, cl, case):
    b = l2_boundedness(cl)
    cid = f"{case}-bounded"
    if b.holds:
        rates = "; ".join(f"{w}' = {fmt(r)}" for w, r in b.rates.items())
        ev = (f"V <= V(0) bounds every error coordinate; V-dot = {fmt(cl.vdot_claimed_e)} makes "
              f"{', '.join(v.name for v in b.l2)} square-integrable; the states the errors do not fix "
              f"({', '.join(map(str, b.free))}) have rates that are sums of products of two of those ({rates}), "
              f"integrable by Cauchy-Schwarz: they converge to finite limits (not, in general, to 0). "
              f"Every state is bounded.")
        return _claim(d.name, cid, HOLDS_IF if b.conditions else HOLDS, ev, condition=" and ".join(b.conditions))
    return _claim(d.name, cid, UNDECIDED, f"not shown: {b.reason}")


#: The claims of the paper's case, in ledger order: claim id ``{case}-{suffix}`` -> check (design, closed loop, case).
PAPER_CHECKS = {
    "vdot-steps": _steps_claim,
    "vdot": _vdot_claim,
    "closed-loop": _closed_loop_claim,
    "convergence": _convergence_claim,
    "bounded": _bounded_claim,
}


def paper_claims(d) -> list[Claim]:
    """The claims of the paper's case ``d.paper`` ('known' or 'adaptive'), checked on design ``d``.

    Each goes through `design.claim.decided`: a check that raises is ``undecided``, with the reason.
    """
    case = d.paper
    try:
        cl = closed_loop(d)
    except Exception:
        cl = None  # each check then meets the error itself, and says so
    out = []
    for suffix, check in PAPER_CHECKS.items():
        cid = f"{case}-{suffix}"
        eq, st = STATEMENTS[cid]
        out.append(decided(lambda check=check: check(d, cl if cl is not None else closed_loop(d), case),
                           d.name, cid, eq, st))
    return out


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
from .settle import SETTLE_TOL

__all__ = ["NMPC_REGISTRY", "nmpc_claims", "torque_bound_claim", "closed_loop_time_claim", "no_spin_up_claim",
           "fallback_proof", "soak_runs", "SETTLE_TOL", "starts"]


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


#: (design, its lowered Functions) of the design whose claims were decided last: its claims share one lowering
_LOWERED: list = [None, None]


def _lowered(d):
    """`design.rti.lower_nmpc` of ``d``, built once for all its claims (the same design object: a value)."""
    from .rti import lower_nmpc

    if _LOWERED[0] is not d:
        _LOWERED[:] = [d, lower_nmpc(d)]
    return _LOWERED[1]


def starts(d) -> list:
    """The initial states the closed-loop claim is measured from: x0, x0 with x3 0.1 larger, x0 x 1.2, and
    x0 with x1's sign flipped: a neighbourhood of the design's start, not one point."""
    x0 = [float(v) for v in d.x0]
    up = list(x0)
    up[-1] += 0.1
    flip = [-x0[0]] + x0[1:]
    return [tuple(x0), tuple(up), tuple(1.2 * v for v in x0), tuple(flip)]


def closed_loop_time_claim(d) -> Claim:
    """The measured time from which the plant stays settled (the design's `design.settle.Settle` groups: |x| <
    `SETTLE_TOL` by default) from each of `starts`, at the sample period and torque bound."""
    from .rti import closed_loop

    g = d.default_gains
    xs = starts(d)
    unit = "/".join(dict.fromkeys(i.unit for i in d.plant.inputs))
    statement = (f"from x0 = {xs[0]} and {len(xs) - 1} states near it, with |tau| <= {g['tau_max']:g} {unit} and a "
                 f"sample of {d.sample:g} s, {' and '.join(g.text for g in d.settle)}"
                 f"{'' if d.setpoint is None else f' from the set point {d.setpoint}'} from t_s on, before t_final = "
                 f"{d.t_final:g} s")
    low = _lowered(d)
    times, notes, failed = [], [], []
    for x0 in xs:
        run = closed_loop(low, x0, d.t_final)
        ts = run.settle_time(d.settle, d.target_state)
        projected = sum(1 for v in run.viol[1:] if v > 1e-9)
        end = float(np.linalg.norm(run.x[-1] - np.asarray(d.target_state)))
        off = "|x|" if d.setpoint is None else "|x - set point|"
        notes.append(f"{x0}: " + (f"not settled, {off} = {end:.3g} at t_final" if ts is None else f"t_s = {ts:.4g} s")
                     + f" ({sum(run.taken)} QPs in {len(run.taken)} samples, peak |tau| = "
                       f"{float(abs(run.tau).max()):.6g} {unit}, {projected} QP answers after the first sample "
                       f"projected back onto their bounds, the worst by {max(run.viol[1:], default=0.0):.3g})")
        (failed if ts is None else times).append(ts)
    how = ("numerical: the real-time iteration (CasADi's virtual machine, bit-identical to the C) on the plant at "
           "its parameters, integrated by RK4 with 20 sub-steps per sample")
    evidence = f"{how}: " + "; ".join(notes) + "."
    if failed:
        return Claim(d.name, "closed-loop-time", "", statement, FAILS, "", evidence, kind=NUMERICAL)
    return Claim(d.name, "closed-loop-time", "", statement, HOLDS, "", evidence, kind=NUMERICAL,
                 figure=f"t_s = {times[0]:.4g} s from x0, at most {max(times):.4g} s")


def _coupling_proof(d, x, xdot, y, q, definitions, T, dt, pos, params) -> tuple[bool | None, str]:
    """The energy argument of a fallback with a `design.fallback.Coupling` (after E' = sum tau_i y_i): the
    coupling's identity, the composed law's power -alpha sum c_i y_i^2 for every gain and turn, alpha > 0, and
    each gain c_i > 0 over the share w in [0, 1]."""
    fb, pl = d.fallback, d.plant
    cp = fb.coupling
    k = cp.state
    if len(y) != 2:
        return None, f"a fallback coupling needs two outputs (its turn is a 2 x 2 skew matrix), got {len(y)}"
    off = sp.cancel(sp.together((sp.sympify(xdot[k]) - cp.coefficient(q) * cp.regressor(x)).subs(definitions)))
    if off != 0:
        return False, (f"exact: along the plant, x{k + 1}' - ({cp.coefficient_text}) {cp.regressor_text} = {off}: the "
                       "monitor's in-flight estimate is not of the plant's coefficient")
    qp = {n: pos[n] for n in pl.param_names}
    law = [sp.sympify(v) for v in fb.law(x, qp, T, dt)]
    c_x = fb.gains(qp, dt, fb.share(x, qp))
    composed = fb.compose(c_x, cp.turn(list(x), qp, sp.sign(cp.coefficient(qp)), c_x, cp.turn_rate), y, T)
    if any(sp.sympify(a - b) != 0 for a, b in zip(law, composed)):
        return False, ("exact: the fallback's law is not alpha (-c o y + g S y) of its gains and turn (its "
                       "difference from that form is not 0), the form whose power the proof bounds")
    C = [sp.Symbol(f"c{i + 1}", positive=True) for i in range(2)]
    G, W = sp.Symbol("g", real=True), sp.Symbol("w", real=True)
    raw = fb.turned(C, G, y)
    alpha = T / fb.bound(raw, T)
    power = sum(ti * yi for ti, yi in zip(fb.compose(C, G, y, T), y))
    residual = sp.expand(power + alpha * sum(ci * yi ** 2 for ci, yi in zip(C, y)))
    if residual != 0:
        return False, (f"exact: E' = sum_i tau_i y_i along the plant, but the law's power is not -alpha sum_i c_i "
                       f"y_i^2: it leaves {sp.factor(residual.subs(alpha, sp.Symbol('alpha')))}, which the turn g "
                       "makes positive")
    if alpha.is_positive is not True:
        return None, f"the law's scaling alpha = {alpha} is not positive for every value"
    for i, ci in enumerate(fb.gains({n: pos[n] for n in pl.param_names}, dt, W)):
        low = sp.solveset(sp.sympify(ci) <= 0, W, sp.Interval(0, 1))
        if not low.is_empty:
            return None, f"the fallback's gain c_{i + 1} = {ci} is not positive where its share w lies in {low}"
    return True, (f"exact: along the plant, E' = sum_i tau_i y_i for every input and parameter (E = {fb.storage_text}, "
                  f"y = {fb.outputs_text}) and x{k + 1}' = ({cp.coefficient_text}) {cp.regressor_text} (identities of "
                  "rational functions); the law tau = alpha (-c o y + g S y) has power -alpha sum_i c_i y_i^2 for "
                  "every gain c and every turn g (an identity: S is skew), alpha = "
                  f"{sp.sstr(alpha.doit())} > 0, and each c_i > 0 for every share w in [0, 1] (solveset over the "
                  "interval), so E' <= 0 while the fallback acts, on every body, at every bound and sample")


def fallback_proof(d) -> tuple[bool | None, str]:
    """(holds, evidence) of the fallback's energy argument, exactly: E' = sum_i tau_i y_i along the plant for
    every input and parameter (an identity of rational functions), and tau_i y_i <= 0 for every y_i under the
    law (the sets where it is > 0 solved over the reals). None when the law is not of the form the proof needs."""
    fb, pl = d.fallback, d.plant
    params, definitions = pl.sympy_params()
    x = list(pl.sympy_states())
    q = {n: params[n] for n in pl.param_names}
    t = [sp.Symbol(f"t{i + 1}", real=True) for i in range(pl.nu)]
    xdot = pl.dynamics(x, pl.normalised(t, params), params)
    E = sp.sympify(fb.storage(x, q))
    y = [sp.sympify(v) for v in fb.outputs(x, q)]
    edot = sum(sp.diff(E, xi) * sp.sympify(fi) for xi, fi in zip(x, xdot))
    residual = sp.cancel(sp.together((edot - sum(ti * yi for ti, yi in zip(t, y))).subs(definitions)))
    if residual != 0:
        return False, (f"exact: along the plant, E' - sum_i tau_i y_i = {residual} for E = {fb.storage_text}, "
                       f"y = {fb.outputs_text}: E' is not the power of the inputs, so the law does not bound it")
    T, dt = sp.Symbol("tau_max", positive=True), sp.Symbol("dt", positive=True)
    pos = {n: sp.Symbol(n, positive=True) for n in pl.param_names}  # the law's gains need positive moments
    law = [sp.sympify(v).subs({params[n]: pos[n] for n in pl.param_names}) for v in fb.law(x, q, T, dt)]
    rates = [sp.sympify(c).subs({params[n]: pos[n] for n in pl.param_names}) for c in fb.rates(q, dt)]
    if fb.coupling is not None:
        return _coupling_proof(d, x, xdot, y, q, definitions, T, dt, pos, params)
    found = []
    Z = sp.Symbol("Z", real=True)
    for i, (yi, li, ci) in enumerate(zip(y, law, rates)):
        if ci.is_positive is not True:
            return None, f"the fallback's rate gain c_{i + 1} = {ci} is not positive for every value"
        # with y_i = tau_max Z / c_i (a positive scaling, so y_i and Z have one sign), tau_i / tau_max must be
        # a function of Z alone; then tau_i y_i = tau_max^2 / c_i (Z tau_i / tau_max) has the sign of Z tau_i
        unit = sp.simplify(li.subs(yi, T * Z / ci) / T) if yi.is_Symbol else None
        if unit is None or unit.free_symbols - {Z}:
            return None, f"the fallback's {pl.input_names[i]} = {li} is not a function of c_{i + 1} y_{i + 1} / tau_max"
        power = sp.piecewise_fold((Z * unit).rewrite(sp.Piecewise))
        up = sp.solveset(power > 0, Z, sp.S.Reals)
        if not up.is_empty:
            found.append(f"{pl.input_names[i]} y_{i + 1} > 0 where c_{i + 1} y_{i + 1} / tau_max lies in {up} "
                         f"({pl.input_names[i]} = {li})")
    if found:
        return False, "exact: E' = sum_i tau_i y_i along the plant, but " + "; ".join(found)
    return True, (f"exact: along the plant, E' = sum_i tau_i y_i for every input and parameter (E = "
                  f"{fb.storage_text}, y = {fb.outputs_text}: an identity of rational functions); under the law, "
                  "tau_i / tau_max is a function of z = c_i y_i / tau_max alone (c_i > 0 for every inertia and "
                  "sample) and z tau_i <= 0 for every real z (the set where it is > 0 is empty, solveset over the "
                  "reals), so tau_i y_i <= 0: E' <= 0 while the fallback acts, on every body, at every bound and "
                  "sample")


#: The soak of claim no-spin-up: (x0, the true plant parameters' factors on the model's, gyro noise, seed):
#: the design's start on its model body, and two runs of the flight world without a monitor end faster than
#: they started (the first: E 1.07 times its start after 60 s) or leave rest far behind (the second: its body
#: has j1 < j2, J12 the other sign from the model's, so the plan steers x3 the wrong way).
SOAK = (((0.5, 0.5, 0.5), (1.0, 1.0, 1.0), 1e-3, 1),
        ((-0.498, 0.542, -1.169), (0.984, 1.085, 0.955), 1e-3, 19),
        ((0.443, 0.991, -0.738), (0.95, 1.089, 0.938), 1e-3, 12))
SOAK_T = 60.0


def soak_runs(d, cases=None, t_final: float = SOAK_T) -> list:
    """The real-time iteration with its monitor in closed loop on each case of ``cases`` (default: the fallback's
    own, else `SOAK`): (case, ClosedLoop)."""
    from .rti import closed_loop

    if cases is None:
        cases = d.fallback.cases if d.fallback is not None and d.fallback.cases is not None else SOAK
    low = _lowered(d)
    p = np.asarray(d.vector_defaults, float)
    npl = len(d.plant.params)
    out = []
    for x0, factors, noise, seed in cases:
        true = p[:npl] * np.asarray(factors, float)
        out.append(((x0, factors, noise, seed), closed_loop(low, x0, t_final, params=p, true_params=true,
                                                            noise=noise, seed=seed)))
    return out


def _rule_says(d, run, p) -> list:
    """The monitor's stated rule, recomputed from a run's record: 1 on each sample it hands over (latched)."""
    fb = d.fallback
    cp = fb.coupling
    npl = len(d.plant.params)
    base = dict(zip(d.plant.param_names, p[:npl]))
    dt = run.t[1] - run.t[0]
    said, on, refused, envelope, e_cold, tr_cold = [], 0, 0, 0.0, 0.0, 0.0
    sxy = syy = 0.0
    for k, (meas, taken, tr) in enumerate(zip(run.measured, run.taken, run.t_remaining)):
        if not on:
            refused = 0 if taken else min(refused + 1, fb.refused_samples)
            e = float(fb.storage(list(meas), base))
            if k == 0:  # the cold plan's energy envelope: the most storage over the states it predicts
                nodes = d.rollout(list(run.cold_plan), list(meas), list(p), dt)
                envelope, e_cold, tr_cold = max(float(fb.storage(list(v), base)) for v in nodes), e, tr
            elif cp is not None:  # the coupling's estimate, from the last measurement and this one
                last = run.measured[k - 1]
                phi = dt * (float(cp.regressor(list(last))) + float(cp.regressor(list(meas)))) / 2
                sxy, syy = sxy + phi * (meas[cp.state] - last[cp.state]), syy + phi * phi
            due = run.t[k] - run.t[0] + tr
            slack = 1e-9 * max(1.0, due)  # the step sums its dt; the rule here multiplies
            late, harm = (tr > fb.rest_time and due > ratio * tr_cold + slack
                          for ratio in (fb.deadline_ratio, fb.harm_deadline_ratio))
            contradicted = False
            if cp is not None:
                theta = float(cp.coefficient(base))
                contradicted = syy >= cp.excitation and sxy * theta < cp.ratio * theta * theta * syy
            on = int(refused >= fb.refused_samples or not (0.0 <= tr <= d.t_cap) or e > fb.energy_ratio * envelope
                     or late or (harm and e > e_cold) or contradicted)
        said.append(on)
    return said


def no_spin_up_claim(d) -> Claim:
    """The fallback cannot raise the energy (exact), and the monitor hands over by its stated rule (a soak)."""
    fb = d.fallback
    statement = (f"while the fallback {fb.text} acts, E cannot increase; the monitor hands over on the first "
                 f"sample where every QP was refused {fb.refused_samples} samples running, Tr leaves [0, "
                 f"{d.t_cap:g}] s, E(x) exceeds {fb.energy_ratio:g} times the cold plan's energy envelope, or Tr "
                 f"exceeds {fb.rest_time:g} s and the time since the cold start plus Tr exceeds {fb.deadline_ratio:g} "
                 f"times the cold plan's Tr ({fb.harm_deadline_ratio:g} times while E(x) is above its cold value)"
                 + ("" if fb.coupling is None else ", or " + fb.coupling.rule_text))
    holds, proof = fallback_proof(d)
    if holds is None:
        return Claim(d.name, "no-spin-up", "", statement, UNDECIDED, "", proof)
    if not holds:
        return Claim(d.name, "no-spin-up", "", statement, FAILS, "", proof + ".", kind=EXACT)
    p = np.asarray(d.vector_defaults, float)
    npl = len(d.plant.params)
    notes, wrong, rose = [], [], []
    for (x0, factors, _noise, _seed), run in soak_runs(d):
        said = _rule_says(d, run, p)
        if said != list(run.fallback):
            k = next(i for i, (a, b) in enumerate(zip(said, run.fallback)) if a != b)
            wrong.append(f"{x0} on the body x {factors}: the rule says {said[k]}, the step {run.fallback[k]}, "
                         f"at sample {k}")
        j = {n: v for n, v in zip(d.plant.param_names, p[:npl] * np.asarray(factors, float))}
        E = np.array([float(fb.storage(list(v), j)) for v in run.x])
        first = next((k for k, f in enumerate(run.fallback) if f), None)
        if first is None:
            notes.append(f"{x0}, body x {factors}: no hand-over, E {E[0]:.4g} -> {E[-1]:.4g} J")
            continue
        after = E[first:]
        if after[-1] > after[0]:
            rose.append(f"{x0}, body x {factors}: E {after[0]:.6g} J at the hand-over, {after[-1]:.6g} J at the end")
        notes.append(f"{x0}, body x {factors}: handed over at t = {run.t[first]:.4g} s, E {E[0]:.4g} J at the "
                     f"start, {after[0]:.4g} J at the hand-over, {after[-1]:.4g} J at {SOAK_T:g} s")
    how = (f"numerical: the real-time iteration with its monitor on the true body (RK4, 20 sub-steps), gyro noise "
           f"on the measurement, {SOAK_T:g} s from each start; the rule recomputed from each run's measurements, "
           "QP counts and plans")
    evidence = f"{proof}. Switching, {how}: " + "; ".join(notes)
    if wrong or rose:
        return Claim(d.name, "no-spin-up", "", statement, FAILS, "",
                     evidence + ". Fails: " + "; ".join(wrong + rose) + ".", kind=NUMERICAL)
    return Claim(d.name, "no-spin-up", "", statement, HOLDS, "", evidence + ".", kind=NUMERICAL)


NMPC_REGISTRY = {
    "torque-bound": NmpcClaimCheck(
        torque_bound_claim, "every output satisfies |tau_i| <= tau_max by construction",
        "The output is the QP's first input clipped to the bound: decided exactly on the output map, "
        "whatever the QP solver returns (its requirement).", requirement=True),
    "closed-loop-time": NmpcClaimCheck(
        closed_loop_time_claim, "settled (|x| < 1e-3, or the design's groups) from t_s on, in closed loop",
        "The real-time iteration run on the plant from the design's x0 and three states near it: the settling "
        "times, numerical evidence."),
    "no-spin-up": NmpcClaimCheck(
        no_spin_up_claim, "the fallback cannot raise the energy, and the monitor hands over by its rule",
        "The step's monitor hands the actuators to a saturated damping law when the plan fails its checks: "
        "E' <= 0 under that law is proved exactly on the plant; the switching is checked over a soak."),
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

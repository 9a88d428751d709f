"""The claims of an estimator: observability and identifiability (exact), consistency of its NEES (numerical).

A registry like `design.nmpc_claims.NMPC_REGISTRY`: id -> check. ``observability`` is the
requirement (`rbsteer generate` refuses an estimator of quantities its measurements cannot
identify); ``estimator-consistency`` runs the filter (`design.ekf`, CasADi's virtual machine)
in Monte Carlo in the world its `design.estimator.Trial` states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from .checks.observability import observation_rank
from .claim import FAILS, HOLDS, HOLDS_IF, NUMERICAL, UNDECIDED, Claim, decided
from .text import fmt

__all__ = ["ESTIMATOR_REGISTRY", "estimator_claims", "observability_claim", "consistency_claim", "augmented_fields",
           "nees_runs", "chi2_band", "OBSERVABILITY_DEPTH"]

#: Lie derivatives up to this depth (h, L h, L L h) choose the certificate; one more on each degenerate set.
OBSERVABILITY_DEPTH = 2


@dataclass(frozen=True)
class EstimatorClaimCheck:
    check: object
    statement: str
    explanation: str
    requirement: bool = False


def augmented_fields(d):
    """(fields, outputs, z, params) of the estimator's model on symbols: the drift f and one field g_k per input
    (the model is affine in the inputs; `ValueError` if not), outputs y_i = x_i, z = (x, eta)."""
    pl = d.plant
    x = list(pl.sympy_states())
    eta = [sp.Symbol(n, real=True) for n in d.estimated_names]
    p = [sp.Symbol(n, positive=True) for n in d.vector_names]
    tau = [sp.Symbol(f"_in{k}", real=True) for k in range(pl.nu)]
    F = [sp.expand(sp.sympify(v)) for v in d.augmented(x + eta, tau, p)]
    f0 = [v.subs({t: 0 for t in tau}) for v in F]
    gs = [[sp.diff(v, t) for v in F] for t in tau]
    rest = [sp.expand(v - a - sum(g[i] * t for g, t in zip(gs, tau))) for i, (v, a) in enumerate(zip(F, f0))]
    if any(r != 0 for r in rest) or any(sp.Matrix(g).has(*tau) for g in gs):
        raise ValueError("the estimator's model is not affine in its inputs; the Lie-derivative test needs that form")
    fields = {"f": sp.Matrix(f0), **{f"g{k + 1}": sp.Matrix(g) for k, g in enumerate(gs)}}
    outputs = {f"y{i + 1}": xi for i, xi in enumerate(x)}
    return fields, outputs, x + eta, p[:len(pl.params)]


def observability_claim(d) -> Claim:
    """The rank of the observation codistribution of the plant with its estimated quantities as states."""
    names = ", ".join(d.state_names)
    statement = (f"the measured {', '.join(d.plant.state_names)} and the inputs identify ({names}): the gradients of "
                 f"the outputs' Lie derivatives along the model with the quantities as constant states span "
                 f"R^{d.nz}")
    fields, outputs, z, params = augmented_fields(d)
    res = observation_rank(fields, outputs, z, params, depth=OBSERVABILITY_DEPTH)
    how = (f"exact: outputs y = ({', '.join(d.plant.state_names)}), fields {{{', '.join(fields)}}} of the model "
           f"({d.inputs} inputs), Lie derivatives to depth {OBSERVABILITY_DEPTH}")
    if res.holds is None:
        return Claim(d.name, "observability", "", statement, UNDECIDED, "", f"{how}: {res.note}.")
    if res.holds is False:
        dirs = "; ".join(str(tuple(sp.simplify(v) for v in V)) for V in res.kernel)
        return Claim(d.name, "observability", "", statement, FAILS, "",
                     f"{how}: rank {res.rank} of {res.n}; the direction(s) V = {dirs} in ({names}) annihilate every "
                     "gradient chosen, L_V h = 0 and [F, V] is parallel to V for every field F, so every Lie "
                     "derivative of every depth is annihilated by V: the rank is below "
                     f"{res.n} at every state, and the combination along V is not identifiable.")
    cond = " and ".join(f"{fmt(c)} != 0" for c in res.condition)
    deg = "; ".join(f"where {fmt(f)} = 0: {note}" for f, (_, note) in res.degenerate.items())
    ev = (f"{how}: the gradients of {{{', '.join(res.labels)}}} have determinant {fmt(res.determinant)}, so the "
          f"rank is {res.n} wherever it is nonzero" + (f"; {deg}" if deg else "")
          + ". The quantities are constant in the model (random walks in the filter): their identification needs "
          "the excitation the condition states, for as long as the filter's process noise lets them drift.")
    return Claim(d.name, "observability", "", statement, HOLDS_IF if cond else HOLDS, cond, ev,
                 math=[("\\det", res.determinant)])


def chi2_band(dof: int, p: float = 0.95) -> tuple:
    """The two-sided ``p`` interval of a chi-squared variable with ``dof`` degrees of freedom (Wilson-Hilferty:
    relative error below 1e-3 for dof >= 50)."""
    zq = {0.95: 1.959963984540054, 0.99: 2.5758293035489004}[p]
    c = 2 / (9 * dof)
    return tuple(dof * (1 - c + s * zq * math.sqrt(c)) ** 3 for s in (-1, 1))


def _truth_step(d):
    n, nu, npar = d.nz, d.plant.nu, len(d.vector_names)
    z, tau, p, dt = ca.SX.sym("z", n), ca.SX.sym("tau", nu), ca.SX.sym("p", npar), ca.SX.sym("dt")
    out = d.discrete([z[i] for i in range(n)], [tau[k] for k in range(nu)], [p[i] for i in range(npar)], dt)
    return ca.Function("truth", [z, tau, p, dt], [ca.vertcat(*out)])


def _tangent(d, eta):
    """An orthonormal basis of the directions of z that keep the physical set's equalities (to first order)."""
    n, nx = d.nz, d.plant.nx
    e = ca.SX.sym("e", n - nx)
    g = d.constraints([e[i] for i in range(n - nx)])
    if not g:
        return np.eye(n)
    G = np.hstack([np.zeros((len(g), nx)), np.asarray(ca.Function("G", [e], [ca.jacobian(ca.vertcat(*g), e)])(eta))])
    _, s, vt = np.linalg.svd(G)
    return vt[len(g):].T


def nees_runs(d, trial=None, gains=None):
    """(times, mean NEES at each checked time, dof per run): the filter of ``d`` (CasADi's virtual machine, all
    runs at once by ``map``) in the world of ``trial`` (default ``d.trial``), with run-time gains ``gains``."""
    from .ekf import lower_ekf

    t = trial or d.trial
    low = lower_ekf(d, "nees")
    n, nx, M = d.nz, d.plant.nx, t.runs
    p = np.asarray(d.vector_defaults, float)
    if gains:
        p = p.copy()
        for k, v in gains.items():
            p[list(d.vector_names).index(k)] = v
    rng = np.random.default_rng(t.seed)
    _, _, p0 = d.noise(list(p))
    nominal = np.asarray(d.nominal(list(p)), float)
    etas = nominal + np.sqrt(np.asarray(p0, float)) * rng.standard_normal((M, n - nx))
    etas = np.array([np.asarray(d.project(list(e)), float) for e in etas])
    Z = np.vstack([np.tile(np.asarray(d.plant.x0, float), (M, 1)).T, etas.T])
    bases = [_tangent(d, etas[m]) for m in range(M)]
    truth, init, step = _truth_step(d).map(M), low.init.map(M), low.step.map(M)
    P_ = np.tile(p, (M, 1)).T
    steps = int(round(t.duration / d.sample))
    dt = d.sample
    times, nees = [], []
    zh = Ph = None
    tau = np.zeros((d.plant.nu, M))
    P_ = ca.DM(P_)  # the filters' state stays in CasADi between samples: numpy only where NEES is computed
    for k in range(steps + 1):
        y = Z[:nx] + t.gyro_sigma * rng.standard_normal((nx, M))
        if k == 0:
            zh, Ph = init.call([y, P_])
        else:
            zh, Ph = step.call([zh, Ph, y, tau, P_, dt])
        if k % t.every == 0:
            zh, Ph = zh.full(), Ph.full()
            e = Z - zh
            vals = []
            for m in range(M):
                U = bases[m]
                P = Ph[:, m].reshape(n, n)
                et = U.T @ e[:, m]
                vals.append(float(et @ np.linalg.solve(U.T @ P @ U, et)))
            times.append(k * dt)
            nees.append(float(np.mean(vals)))
        tau = np.array([[t.amplitude * math.sin(2 * math.pi * k * dt / t.periods[i])] * M for i in range(d.plant.nu)])
        Z = truth.call([Z, tau, P_, dt])[0].full()
    return np.array(times), np.array(nees), bases[0].shape[1]


def consistency_claim(d) -> Claim:
    """The mean NEES of ``trial.runs`` Monte Carlo runs inside its chi-squared band at most checked times."""
    t = d.trial
    statement = (f"the filter is consistent: over {t.runs} Monte Carlo runs of {t.duration:g} s at dt = {d.sample:g} s "
                 f"(gyro noise {t.gyro_sigma:g} rad/s, the true quantities drawn from the filter's prior and projected "
                 f"onto the physical set), the mean NEES lies in its two-sided 95% chi-squared band at >= "
                 f"{100 * t.inside:g}% of the checked times")
    times, nees, dof = nees_runs(d)
    lo, hi = (v / t.runs for v in chi2_band(t.runs * dof))
    inside = float(np.mean((nees >= lo) & (nees <= hi))) if np.all(np.isfinite(nees)) else 0.0
    above, below = int(np.sum(nees > hi)), int(np.sum(nees < lo))
    ev = (f"numerical: the filter's Functions (CasADi's virtual machine, the C's arithmetic) on {t.runs} runs, the "
          f"truth the model's RK4 with the true quantities constant, inputs {t.amplitude:g} sin(2 pi t / T_k) with T = "
          f"{t.periods[:d.plant.nu]} s, seed {t.seed}; NEES in the {dof}-dimensional tangent space of the physical "
          f"set at the truth (e' (U'PU)^-1 e, U its orthonormal basis), every {t.every} samples ({len(times)} times); "
          f"band [{lo:.4g}, {hi:.4g}] for the mean of {t.runs} (chi-squared with {t.runs * dof} degrees of freedom, "
          f"Wilson-Hilferty): {100 * inside:.1f}% inside, {above} above, {below} below; mean NEES over time "
          f"{float(np.mean(nees)):.4g} (expected {dof}), largest {float(np.max(nees)):.4g}")
    fig = f"{100 * inside:.1f}% of times in the 95% band, mean NEES {float(np.mean(nees)):.3g} of {dof}"
    verdict = HOLDS if inside >= t.inside else FAILS
    return Claim(d.name, "estimator-consistency", "", statement, verdict, "", ev + ".", kind=NUMERICAL, figure=fig)


ESTIMATOR_REGISTRY = {
    "observability": EstimatorClaimCheck(
        observability_claim, "the measurements and inputs identify the state and the estimated quantities",
        "The rank of the observation codistribution of the plant with the estimated quantities as states, from "
        "Lie derivatives of the outputs along the drift and every input field: exact, with the conditions under "
        "which it is full (its requirement: an estimator of what cannot be identified is not generated).",
        requirement=True),
    "estimator-consistency": EstimatorClaimCheck(
        consistency_claim, "the mean NEES of Monte Carlo runs lies in its chi-squared band",
        "The filter run in Monte Carlo in the world its trial states; the normalised estimation error squared, "
        "averaged over the runs, against its two-sided 95% chi-squared band: numerical evidence."),
}


def estimator_claims(d) -> list[Claim]:
    """The estimator's claims, in the order of ``d.claims``; a check that raises is undecided
    (`design.claim.decided`)."""
    out = []
    for cid in d.claims:
        entry = ESTIMATOR_REGISTRY[cid]
        out.append(decided(lambda entry=entry: entry.check(d), d.name, cid, "", entry.statement))
        out[-1].requirement = entry.requirement
    return out

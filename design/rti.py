"""The real-time iteration of an NMPC design as CasADi Functions: its QP by qrqp, the shift, the reference.

One sample of the controller (the same in the generated C and in `NmpcReference`):

1. start: on the first sample the cold guess (`design.nmpc.Nmpc.cold_guess`) from the
   measured x, with zero multipliers; later, the previous plan shifted by one sample;
2. ``cold_iterations`` (first sample) or ``iterations`` (later) Gauss-Newton QPs:
   linearise the residuals r(w) of `design.nmpc.Nmpc.residuals` at w (states by
   single shooting, so J_r holds the shooting sensitivities) and solve the box QP

       min  1/2 dw' (J_r' J_r + mu I) dw + (J_r' r + e_Tr)' dw   s.t.  lbw <= w + dw <= ubw

   with CasADi's active-set solver ``qrqp`` (at most ``qp_max_iter`` iterations,
   warm-started with the previous bound multipliers; Gauss-Newton: the residuals'
   curvature is dropped, mu is the damping), and w + dw projected onto the bounds.
   In Python qrqp runs inside a Function with one more int of work (`design.qp_process`):
   CasADi 3.8.2's qrqp can write one int past the work vector it sizes for itself.
   The projection matters: from a cold start qrqp can stop ("Converged") at a point
   outside its own box (on a cold start of nmpc-detumble, by up to 2,460 N m on
   its sixth QP; CasADi issue 3141 lists qrqp's failure cases). The QP's bound violation before the
   projection is an output (``viol``) that the benchmarks report. A QP is refused
   (w stays, and the iteration stops) when its data are not finite (a rollout that
   overflowed), when qrqp does not finish (max_iter, no search direction), or when
   its step, multipliers or violation are not finite. One QP moves Tr by at most
   ``tr_step`` (a trust region), so that a linearisation far from the plan cannot
   stretch the intervals until the rollout overflows;
   On the first sample, when the cold plan's predicted end misses the set point by more than
   ``cold_miss`` (the ``miss`` Function), the cold QPs are made once more from the guess with its Tr
   ``cold_retry`` times as long (`design.nmpc.Nmpc.cold_retry`), and the plan that misses less is kept;
3. the torque: tau_0 of w clipped to the bound;
4. the next start: w and the multipliers shifted by dt (`shift`) onto the plan's
   new time grid;
5. the monitor (a design with a `design.fallback.Fallback`): ``monitor`` decides from the
   measured x, the plan, the storage at the cold start and the samples running with every
   QP refused whether the plan is handed over to the fallback law; once it is, every later
   sample applies the fallback's torque (no QP) until the controller is initialised.

Every buffer is sized at generation: the Functions have fixed sparsity, and the
C calls them with work arrays from CasADi's size macros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .qp_daqp import GENERATED_NAME, DaqpSolver, amalgamation
from .qp_process import QpSolver

__all__ = ["LoweredNmpc", "lower_nmpc", "MONITOR_VALUES", "monitor_values",
           "NmpcReference", "QP_OPTIONS", "ClosedLoop", "closed_loop", "qp_conditioning"]

#: qrqp quiet, returning its last iterate instead of raising (its return code decides).
QP_OPTIONS = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}


def _vec(items):
    return ca.vertcat(*items)


@dataclass(frozen=True)
class LoweredNmpc:
    """The CasADi Functions of one NMPC design and the sizes the C API needs."""

    design: object
    prefix: str
    guess: ca.Function  # (x, p, dt) -> w
    qp_data: ca.Function  # (w, x, p, dt) -> (h, g, lbx, ubx)
    #: qrqp: (h, g, a, lba, uba, lbx, ubx, x0, lam_x0, lam_a0) -> (x, cost, lam_a, lam_x); None when the design's
    #: QP solver is DAQP, which is C of its own (design.qp_daqp), not a CasADi Function
    qp: ca.Function | None
    update: ca.Function  # (w, dw, lbx, ubx, p) -> (w_next, viol)
    shift: ca.Function  # (w, lam_x, dt) -> (w, lam_x) on the next sample's grid
    output: ca.Function  # (w, p) -> tau
    #: (x, w, p, m, refused, warm, dt) -> (trip, m_next, tau_fb), or None without a fallback
    monitor: ca.Function | None = None
    #: (w, x, p, dt) -> max |x_N - set point| of the plan, or None without a cold retry (Nmpc.cold_retry)
    miss: ca.Function | None = None
    method: str = "rk4"
    #: how the reference solves ``qp``: with the integer work qrqp can write (design.qp_process), as the C
    #: runs it
    solver: object = field(default=None, compare=False)

    def __post_init__(self):
        if self.solver is None:
            d = self.design
            object.__setattr__(self, "solver", QpSolver(self.qp) if self.qp is not None else
                               DaqpSolver(d.layout.nw, d.qp_tol, d.qp_max_iter))

    @property
    def included(self) -> dict:
        """Files of C the generated source includes beside CasADi's (name -> maker of the text from a banner):
        DAQP's, when it is the design's QP solver."""
        return {GENERATED_NAME: amalgamation} if self.qp is None else {}

    @property
    def functions(self) -> tuple:
        """The CasADi Functions the C is generated from (the QP's among them when CasADi generates it)."""
        own = (self.guess, self.qp_data) + ((self.qp,) if self.qp is not None else ()) + (
            self.update, self.shift, self.output)
        return own + tuple(f for f in (self.monitor, self.miss) if f is not None)

    def iterate(self, w, lam_x, x, p, dt, on_qp=None):
        """One Gauss-Newton QP: (w_next, lam_x_next, viol), or None when the QP is refused, as the C refuses it:
        QP data that are not finite (the rollout overflowed), qrqp not finishing (its return code), or a step,
        multipliers or violation that are not finite. ``on_qp(h, viol)``, if given, sees each QP: its Hessian
        (None: data not finite) and its answer's bound violation before the projection (None: refused)."""
        h, g, lbx, ubx = self.qp_data.call([w, x, p, dt])
        if not (h.is_regular() and g.is_regular() and lbx.is_regular() and ubx.is_regular()):  # all finite
            if on_qp is not None:
                on_qp(None, None)
            return None
        out = self._solve(w, lam_x, p, h, g, lbx, ubx)
        if on_qp is not None:
            on_qp(h, None if out is None else out[2])
        return out

    def _solve(self, w, lam_x, p, h, g, lbx, ubx):
        sol, ok = self.solver.solve_dm({"h": h, "g": g, "lbx": lbx, "ubx": ubx, "lam_x0": lam_x})
        if not ok:
            return None
        dw, lam = sol["x"], sol["lam_x"]
        if not (dw.is_regular() and lam.is_regular()):
            return None
        w_next, viol = self.update.call([w, dw, lbx, ubx, p])
        viol = float(viol)
        if not np.isfinite(viol):
            return None
        return w_next.full().ravel(), lam.full().ravel(), viol

    @property
    def nw(self) -> int:
        return self.design.layout.nw

    @property
    def np(self) -> int:
        return len(self.design.vector_names)


def _shooting(d, prefix) -> ca.Function:
    """The shooting map RK4(x, tau, h, p) as one Function, so the C calls it instead of inlining N copies."""
    nx, nu, npar = d.plant.nx, d.plant.nu, len(d.vector_names)
    x, tau, h, p = ca.SX.sym("x", nx), ca.SX.sym("tau", nu), ca.SX.sym("h"), ca.SX.sym("p", npar)
    out = d.rk4([x[i] for i in range(nx)], [tau[i] for i in range(nu)], h, [p[i] for i in range(npar)])
    return ca.Function(f"{prefix}_casadi_shooting", [x, tau, h, p], [_vec(out)], {"cse": True})


def _cholesky(M, n: int, floor: float) -> list:
    """The lower factor L of L L' = M + floor I (n x n, M symmetric positive semi-definite, floor > 0), entry by
    entry: CasADi's MX has no Cholesky, and n is the plant's state size (3 for the rigid body). The floor is
    added to each diagonal entry as a scalar (a constant matrix would be a table of doubles in the C)."""
    L = [[0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            acc = (M[i, j] + floor if i == j else M[i, j]) - sum(L[i][k] * L[j][k] for k in range(j))
            L[i][j] = ca.sqrt(acc) if i == j else acc / L[j][j]
    return L


def _lower_solve(L, B, n: int):
    """L^-1 B by forward substitution, L lower triangular (a list of rows), B with n rows."""
    rows = []
    for i in range(n):
        acc = B[i, :] - sum((L[i][k] * rows[k] for k in range(i)), ca.MX.zeros(1, B.shape[1]))
        rows.append(acc / L[i][i])
    return ca.vertcat(*rows)


def _residuals(d, ws, xs, ps, W, step, DT):
    """(r, J): the QP's residuals and their Jacobian in the step's variables (`design.nmpc.Nmpc.qp_form`)."""
    if d.qp_form != "whitened":
        r = _vec(d.residuals(ws, xs, ps, DT, step))
        return r, ca.jacobian(r, W)
    nx = d.plant.nx
    scale = ca.diag(_vec(d.qp_scale(ps)))
    rho = ps[len(d.plant.params) + d.gain_names.index("rho")]
    e = _vec(d.terminal_error(ws, xs, ps, DT, step))
    A = ca.mtimes(ca.jacobian(e, W), scale)
    L = _cholesky(ca.mtimes(A, A.T), nx, d.terminal_floor)
    white = _lower_solve(L, ca.horzcat(e, A), nx)  # L^-1 [e, A]
    reg = _vec(d.regularisation(ws, ps))
    r = ca.vertcat(ca.sqrt(rho) * white[:, 0], reg)
    J = ca.vertcat(ca.sqrt(rho) * white[:, 1:], ca.mtimes(ca.jacobian(reg, W), scale))
    return r, J


def _qp_parts(d, prefix, F):
    """(qp_data, qp, update): the Gauss-Newton QP's data, qrqp, and the projected step; F the shooting Function.

    qp_data: (w, x, p, dt) -> (H, g, lbx, ubx) with H = J' J + mu I (dense), g = J' r + e_Tr (times Tr's
    unit), and the bounds on the step, J the residuals' Jacobian in the step's variables (the plan's units,
    or scaled by `design.nmpc.Nmpc.qp_scale` in the whitened form); qp: CasADi's conic qrqp (h, g, ...,
    lbx, ubx, ..., lam_x0) -> (x, cost, lam_a, lam_x); update: (w, dw, lbx, ubx, p) -> (w + the step
    projected onto its bounds, in the plan's units, viol), viol the largest bound violation of the step
    before the projection, in the plan's units. Three Functions, called in sequence by the C and by
    `NmpcReference`, so that qrqp's return code (its stats in Python) decides the same in both.
    """
    lay = d.layout
    nx, npar, nw = d.plant.nx, len(d.vector_names), lay.nw

    def step(x, tau, h, p):
        out = F(_vec(x), _vec(tau), h, _vec(p))
        return [out[i] for i in range(nx)]

    W, X, P, DT = ca.MX.sym("w", nw), ca.MX.sym("x", nx), ca.MX.sym("p", npar), ca.MX.sym("dt")
    ws, xs, ps = ca.vertsplit(W), ca.vertsplit(X), ca.vertsplit(P)
    r, Jr = _residuals(d, ws, xs, ps, W, step, DT)
    mu = ps[len(d.plant.params) + d.gain_names.index("mu")]
    H = ca.densify(ca.mtimes(Jr.T, Jr) + mu * ca.MX.eye(nw))
    scaled = d.qp_form == "whitened"
    unit = _vec(d.qp_scale(ps)) if scaled else None
    e_tr = ca.vertcat(ca.MX.zeros(lay.tr), unit[lay.tr]) if scaled else ca.DM([0] * lay.tr + [1])
    grad = ca.mtimes(Jr.T, r) + e_tr  # + the objective's linear term Tr
    lower, upper = d.bounds(ps)
    lbx, ubx = _vec(lower) - W, _vec(upper) - W
    # a trust region on Tr: one QP moves the remaining time by at most tr_step, so that a linearisation far
    # from the plan cannot stretch the intervals until the rollout overflows
    lbx[lay.tr] = ca.fmax(lbx[lay.tr], -d.tr_step)
    ubx[lay.tr] = ca.fmin(ubx[lay.tr], d.tr_step)
    if scaled:
        lbx, ubx = lbx / unit, ubx / unit
    data = ca.Function(f"{prefix}_casadi_qp_data", [W, X, P, DT], [H, grad, lbx, ubx],
                       ["w", "x", "p", "dt"], ["h", "g", "lbx", "ubx"])
    qp = None if d.qp_solver == "daqp" else ca.conic(
        f"{prefix}_casadi_qp", "qrqp", {"h": ca.Sparsity.dense(nw, nw), "a": ca.Sparsity(0, nw)},
        dict(QP_OPTIONS, max_iter=d.qp_max_iter, constr_viol_tol=d.qp_tol, dual_inf_tol=d.qp_tol))
    w, dw, lbx, ubx = (ca.SX.sym(n, nw) for n in ("w", "dw", "lbx", "ubx"))
    p = ca.SX.sym("p", npar)
    if scaled:
        s = _vec(d.qp_scale([p[i] for i in range(npar)]))
        w_next = w + s * ca.fmin(ca.fmax(dw, lbx), ubx)
        viol = ca.mmax(ca.vertcat(s * (lbx - dw), s * (dw - ubx)))
    else:
        w_next = ca.fmin(ca.fmax(w + dw, w + lbx), w + ubx)
        viol = ca.mmax(ca.vertcat(lbx - dw, dw - ubx))
    update = ca.Function(f"{prefix}_casadi_update", [w, dw, lbx, ubx, p], [w_next, viol],
                         ["w", "dw", "lbx", "ubx", "p"], ["w_next", "viol"])
    return data, qp, update


def _shift(d, prefix):
    """The plan moved on by dt, each new interval's input taken from the old interval holding its midpoint.

    Old interval starts: 0, dt, dt + h, dt + 2h, ... (h = Tr / (N - 1)); the new plan
    starts dt later and needs Tr - dt after its first sample. The bound multipliers
    move with their inputs, so the QP starts from the active set it ended with. Once Tr
    is 0 every interval after the first has zero length: their inputs are whatever the
    QP left them (in float, the full bound long after rest, which a refused step then
    applied), and the first interval's, refined at every sample (at rest, the input that
    holds the set point), is the only one the plan means: every new interval takes it. The
    choice of the old interval for one new one is its own Function, called N times: its C
    is written once, not N times over (it was 18 KB of nmpc-detumble-m4f's 66 KB in float).
    """
    lay = d.layout
    N, nu = lay.N, lay.nu
    vec_w, vec_l = ca.SX.sym("w", nu * N), ca.SX.sym("lam_x", nu * N)
    t, dt_s, h_s = ca.SX.sym("t"), ca.SX.sym("dt"), ca.SX.sym("h_old")
    # vec's input of the old interval holding old time t (> dt: every new midpoint is later); the first once the
    # later ones have zero length (Tr = 0)
    at = (h_s > 0) * ca.floor(ca.fmin(1 + (t - dt_s) / ca.fmax(h_s, 1e-12), N - 0.5))
    picked = [[sum((at == j) * vec[nu * j + c] for j in range(N)) for c in range(nu)] for vec in (vec_w, vec_l)]
    pick = ca.Function(f"{prefix}_casadi_shift_pick", [vec_w, vec_l, t, dt_s, h_s],
                       [_vec(picked[0]), _vec(picked[1])], ["w", "lam_x", "t", "dt", "h_old"], ["u", "lam_u"],
                       {"cse": True})
    w, lx, dt = ca.MX.sym("w", lay.nw), ca.MX.sym("lam_x", lay.nw), ca.MX.sym("dt")
    tr = w[lay.tr]
    h_old = tr / (N - 1)
    tr_new = ca.fmax(tr - dt, 0)
    h_new = tr_new / (N - 1)
    mids = [1.5 * dt] + [2 * dt + (k - 0.5) * h_new for k in range(1, N)]
    outs = [pick(w[:nu * N], lx[:nu * N], m, dt, h_old) for m in mids]
    return ca.Function(f"{prefix}_casadi_shift", [w, lx, dt],
                       [ca.vertcat(*[o[0] for o in outs], tr_new), ca.vertcat(*[o[1] for o in outs], lx[lay.tr])],
                       ["w", "lam_x", "dt"], ["w_next", "lam_x_next"])


#: The cap on the cold plan's energy envelope: a rollout that overflowed gives this, not inf or NaN (C99's
#: fmin and fmax, and CasADi's, return the number when one argument is NaN).
ENVELOPE_CAP = 1e300


#: The monitor's values in the controller state, in order (`NmpcReference` and the C's ``monitor`` array); a
#: fallback with a `design.fallback.Coupling` adds `monitor_values`' estimate after them.
MONITOR_VALUES = ("e_envelope", "e_cold", "tr_cold", "elapsed")


def monitor_values(d) -> tuple:
    """The names of design ``d``'s monitor values: `MONITOR_VALUES`, then with a coupling the last measured
    state (``x_prev1`` ..) and the estimate's two sums, of dt phi dx_k (``s_xy``) and of (dt phi)^2 (``s_yy``)."""
    fb = d.fallback
    if fb is None:
        return ()
    if fb.coupling is None:
        return MONITOR_VALUES
    return MONITOR_VALUES + tuple(f"x_prev{i + 1}" for i in range(d.plant.nx)) + ("s_xy", "s_yy")


def _monitor(d, prefix) -> ca.Function:
    """The monitor and the fallback law of `design.fallback` as one Function.

    (x, w, p, m, refused, warm, dt) -> (trip, m_next, tau_fb), for the plan w after this sample's QPs and
    m the monitor's values (`monitor_values`): on a cold sample (warm 0) m_next = (the plan's energy
    envelope: the largest storage over its predicted states x_0 = x, ..., x_N, at most `ENVELOPE_CAP`;
    E(x); the plan's Tr; 0), else m with dt added to the elapsed time; with a coupling, then x and the
    estimate's sums (0 cold; warm, s_xy + dt phi dx_k and s_yy + (dt phi)^2, phi the mean of the regressor at
    the last x and at x, dx_k the change of x_k). trip is 1 when ``refused`` (samples running with every QP
    refused, this one included) reaches the fallback's ``refused_samples``, Tr lies outside [0, t_cap], E(x)
    exceeds ``energy_ratio`` times the envelope, or, with Tr above ``rest_time``, elapsed + Tr exceeds
    ``deadline_ratio`` tr_cold, or exceeds ``harm_deadline_ratio`` tr_cold while E(x) is above e_cold, or, with
    a coupling, s_yy >= its ``excitation`` and s_xy theta < ``ratio`` theta^2 s_yy (the estimate s_xy / s_yy
    below ``ratio`` theta in theta's sign); tau_fb the fallback's law (`design.fallback.Fallback.law`, steering
    by the sign of m's estimate once it was excited, else by the model's).
    """
    fb, lay, pl = d.fallback, d.layout, d.plant
    names = monitor_values(d)
    x, w, p = ca.SX.sym("x", pl.nx), ca.SX.sym("w", lay.nw), ca.SX.sym("p", len(d.vector_names))
    m, refused, warm, dt = ca.SX.sym("m", len(names)), ca.SX.sym("refused"), ca.SX.sym("warm"), ca.SX.sym("dt")
    xs, ws, ps = [x[i] for i in range(pl.nx)], [w[i] for i in range(lay.nw)], [p[i] for i in range(p.numel())]
    ms = [m[i] for i in range(len(names))]
    base, g = d._split_p(ps)
    e = fb.storage(xs, base)
    peak = e
    for node in d.rollout(ws, xs, ps, dt)[1:]:
        peak = ca.fmax(peak, fb.storage(node, base))
    tr = w[lay.tr]
    # arithmetic on 0/1 values, not CasADi's logic and if_else: their C applies || and ?: to reals, which
    # strict compilers refuse (-Wfloat-conversion)
    cold = 1 - warm
    fresh = [ca.fmin(peak, ENVELOPE_CAP), e, tr, 0]
    kept = [ms[0], ms[1], ms[2], ms[3] + dt]
    cp = fb.coupling
    if cp is not None:
        nb = len(MONITOR_VALUES)
        last, sxy, syy = ms[nb:nb + pl.nx], ms[nb + pl.nx], ms[nb + pl.nx + 1]
        phi = dt * (cp.regressor(last) + cp.regressor(xs)) / 2
        fresh += xs + [0, 0]
        kept += xs + [sxy + phi * (xs[cp.state] - last[cp.state]), syy + phi * phi]
    nxt = [warm * a + cold * b for a, b in zip(kept, fresh)]
    envelope, e_cold, tr_cold, elapsed = nxt[:4]
    due = elapsed + tr
    moving = tr > fb.rest_time
    late = moving * (due > fb.deadline_ratio * tr_cold)
    harm = moving * (due > fb.harm_deadline_ratio * tr_cold) * (e > e_cold)
    trip = ca.fmax(ca.fmax(refused >= fb.refused_samples, ca.fmax(tr < 0, tr > d.t_cap)),
                   ca.fmax(e > fb.energy_ratio * envelope, ca.fmax(late, harm)))
    sign = None
    if cp is not None:
        theta = cp.coefficient(base)
        est_xy, est_yy = nxt[-2], nxt[-1]
        trip = ca.fmax(trip, (est_yy >= cp.excitation) * (est_xy * theta < cp.ratio * theta * theta * est_yy))
        trusted = syy >= cp.excitation  # the law steers by m's estimate (frozen at the hand-over) once excited
        sign = trusted * ca.sign(sxy) + (1 - trusted) * ca.sign(theta)
    tau = _vec(fb.law(xs, base, g["tau_max"], dt, sign))
    return ca.Function(f"{prefix}_casadi_monitor", [x, w, p, m, refused, warm, dt], [trip, _vec(nxt), tau],
                       ["x", "w", "p", "m", "refused", "warm", "dt"], ["trip", "m_next", "tau_fb"], {"cse": True})


def lower_nmpc(d, prefix: str | None = None) -> LoweredNmpc:
    """Build the CasADi Functions of NMPC design ``d``, named ``<prefix>_casadi_{guess,qp_data,qp,update,shift,output}``
    (``prefix`` default: ``rbs_`` and the name, as the C's)."""
    prefix = prefix or "rbs_" + d.name.replace("-", "_")
    lay = d.layout
    nx, npar = d.plant.nx, len(d.vector_names)
    x, p, dt, w = ca.SX.sym("x", nx), ca.SX.sym("p", npar), ca.SX.sym("dt"), ca.SX.sym("w", lay.nw)
    xs, ps = [x[i] for i in range(nx)], [p[i] for i in range(npar)]
    guess = ca.Function(f"{prefix}_casadi_guess", [x, p, dt], [_vec(d.cold_guess(xs, ps, dt))],
                        ["x", "p", "dt"], ["w"], {"cse": True})
    tau0 = [w[i] for i in range(lay.nu)]
    output = ca.Function(f"{prefix}_casadi_output", [w, p], [_vec(d.output(tau0, ps))], ["w", "p"], ["tau"])
    F = _shooting(d, prefix)  # one Function, so that its C is written once for the QP data and the miss
    data, qp, update = _qp_parts(d, prefix, F)
    monitor = _monitor(d, prefix) if d.fallback is not None else None
    miss = None
    if d.cold_retry > 1:  # the plan's predicted end against the set point (Nmpc.cold_retry)
        W, X, P, DT = ca.MX.sym("w", lay.nw), ca.MX.sym("x", nx), ca.MX.sym("p", npar), ca.MX.sym("dt")
        end = d.terminal_error(ca.vertsplit(W), ca.vertsplit(X), ca.vertsplit(P), DT,
                               lambda a, u, h, q: ca.vertsplit(F(_vec(a), _vec(u), h, _vec(q))))
        miss = ca.Function(f"{prefix}_casadi_miss", [W, X, P, DT], [ca.mmax(ca.fabs(_vec(end)))],
                           ["w", "x", "p", "dt"], ["miss"])
    return LoweredNmpc(d, prefix, guess, data, qp, update, _shift(d, prefix), output, monitor, miss)


class NmpcReference:
    """The controller's sample in Python, through CasADi's virtual machine: what the C must reproduce.

    ``state`` is a dict with ``w``, ``lam_x`` (numpy arrays), ``warm`` (bool) and, for a design with a
    fallback, ``fallback`` (0 or 1), ``refused`` (samples running with every QP refused) and ``monitor``
    (the values of `monitor_values`), as the C's state struct; `init` gives the cold one.
    """

    def __init__(self, low: LoweredNmpc, on_qp=None):
        self.low = low
        self.on_qp = on_qp  # called with each QP's Hessian (`qp_conditioning`)

    def _iterate(self, w, lx, x, p, dt, n):
        """Up to ``n`` Gauss-Newton QPs from (w, lx), stopping at the first refused: (w, lx, taken, worst
        violation)."""
        low = self.low
        taken, viol = 0, 0.0
        for _ in range(n):
            out = low.iterate(w, lx, x, p, dt, self.on_qp)
            if out is None:  # refused, as the C refuses it: the plan stays, and the iteration stops
                break
            w, lx = out[0], out[1]
            viol = max(viol, out[2])
            taken += 1
        return w, lx, taken, viol

    def init(self) -> dict:
        nw = self.low.nw
        state = {"w": np.zeros(nw), "lam_x": np.zeros(nw), "warm": False}
        if self.low.monitor is not None:
            state.update(fallback=0, refused=0, monitor=np.zeros(len(monitor_values(self.low.design))))
        return state

    def step(self, state: dict, x, p, dt) -> tuple[np.ndarray, dict, dict]:
        """(tau, next state, info): one sample, as the generated C runs it."""
        low, d = self.low, self.low.design
        x, p = np.asarray(x, float), np.asarray(p, float)
        if low.monitor is not None and state["fallback"]:  # handed over: the fallback law, no QP
            tau = low.monitor.call([x, state["w"], p, state["monitor"], state["refused"], 1, dt])[2]
            return tau.full().ravel(), dict(state, warm=True), {
                "taken": 0, "iterations": 0, "t_remaining": float(state["w"][d.layout.tr]), "viol": 0.0,
                "fallback": 1}
        if state["warm"]:
            w, lx, taken, viol = self._iterate(state["w"], state["lam_x"], x, p, dt, d.iterations)
            iters = d.iterations
        else:
            guess = low.guess.call([x, p, dt])[0].full().ravel()
            w, lx, taken, viol = self._iterate(guess, np.zeros(low.nw), x, p, dt, d.cold_iterations)
            iters = d.cold_iterations
            miss = float(low.miss.call([w, x, p, dt])[0]) if low.miss is not None else 0.0
            if not miss <= d.cold_miss:  # the plan misses rest: once more from a longer guess (Nmpc.cold_retry)
                longer = guess.copy()
                longer[d.layout.tr] = min(guess[d.layout.tr] * d.cold_retry, d.t_cap)
                again = self._iterate(longer, np.zeros(low.nw), x, p, dt, d.cold_iterations)
                iters += d.cold_iterations
                miss2 = float(low.miss.call([again[0], x, p, dt])[0])
                if again[2] > 0 and math.isfinite(miss2) and (miss2 < miss or not math.isfinite(miss)):
                    w, lx, viol = again[0], again[1], max(viol, again[3])
                    taken += again[2]
        tau = low.output.call([w, p])[0].full().ravel()
        ws, lxs = (v.full().ravel() for v in low.shift.call([w, lx, dt]))
        nxt = {"w": ws, "lam_x": lxs, "warm": True}
        info = {"taken": taken, "iterations": iters, "t_remaining": float(w[d.layout.tr]), "viol": viol, "plan": w}
        if low.monitor is not None:
            refused = 0 if taken else min(state["refused"] + 1, d.fallback.refused_samples)
            trip, m_next, tau_fb = low.monitor.call([x, w, p, state["monitor"], refused, 1 if state["warm"] else 0, dt])
            fallback = int(float(trip) != 0)
            if fallback:
                tau = tau_fb.full().ravel()
            nxt.update(fallback=fallback, refused=refused, monitor=m_next.full().ravel())
            info["fallback"] = fallback
        return tau, nxt, info


@dataclass
class ClosedLoop:
    """A sampled closed-loop run of an NMPC design: sample times, states, torques and QP diagnostics."""

    t: np.ndarray  # sample times, s (t[0] = 0)
    x: np.ndarray  # (n + 1, nx) states at the samples
    tau: np.ndarray  # (n, nu) torque applied on each sample
    taken: list  # QPs taken on each sample
    viol: list  # the worst QP bound violation before projection, per sample
    fallback: list = field(default_factory=list)  # 1 on each sample the fallback law acted (with a monitor)
    measured: list = field(default_factory=list)  # the x the controller was given on each sample
    t_remaining: list = field(default_factory=list)  # Tr of the plan after each sample's QPs
    cold_plan: np.ndarray | None = None  # the first sample's plan after its QPs

    def settle_time(self, tol, target=None) -> float | None:
        """The first sample time from which the state is settled to the end; None if it is not at the end.

        ``tol``: a number (|x - target| < tol) or a design's `design.settle.Settle` groups (each group below its
        own); ``target``: the set point the state is measured from (None: the origin)."""
        from .settle import Settle, settled_mask

        groups = tol if isinstance(tol, tuple) else (Settle(self.x.shape[1], float(tol), ""),)
        x = self.x if target is None else self.x - np.asarray(target, float)
        above = np.nonzero(~settled_mask(groups, x))[0]
        if len(above) == 0:
            return 0.0
        last = above[-1]
        return None if last == len(self.x) - 1 else float(self.t[last + 1])


def closed_loop(low: LoweredNmpc, x0, t_final: float, dt: float | None = None, params=None, true_params=None,
                tau_max: float | None = None, substeps: int = 20, noise: float = 0.0, seed: int = 0,
                lag: float = 0.0, on_qp=None) -> ClosedLoop:
    """Run the controller every dt on the plant integrated by RK4 (``substeps`` per sample), the torque held.

    ``params``: the controller's run-time vector (default: the design's); ``true_params``: the
    plant's (default: the controller's); ``tau_max``: the actuator's clip (default: none beyond the
    controller's own); ``noise``: the standard deviation of Gaussian noise on the measured x;
    ``lag``: the new torque reaches the plant ``lag`` s into the sample, the previous one (zero
    before the first) held until then by one RK4 step, the rest of the sample by ``substeps``; ``on_qp``:
    called with each QP's Hessian (`NmpcReference`).
    """
    from .integrate import plant_rk4

    d = low.design
    dt = d.sample if dt is None else dt
    p = np.asarray(d.vector_defaults if params is None else params, float)
    pp = np.asarray(p[:len(d.plant.params)] if true_params is None else true_params, float)
    F = plant_rk4(d.plant, substeps)
    F1 = plant_rk4(d.plant, 1) if lag > 0 else None
    held = np.zeros(d.plant.nu)
    ref = NmpcReference(low, on_qp)
    rng = np.random.default_rng(seed)
    n = int(round(t_final / dt))
    x = np.asarray(x0, float)
    xs, taus, taken, viol, fallback, measured, trs, state = [x], [], [], [], [], [], [], ref.init()
    cold = None
    for _ in range(n):
        meas = x + noise * rng.standard_normal(x.shape) if noise > 0 else x
        tau, state, info = ref.step(state, meas, p, dt)
        if tau_max is not None:
            tau = np.clip(tau, -tau_max, tau_max)
        if lag > 0:
            x = np.asarray(F1(x, held, pp, lag)).ravel()
            held = tau
        x = np.asarray(F(x, tau, pp, dt - lag)).ravel()
        xs.append(x)
        taus.append(tau)
        taken.append(info["taken"])
        viol.append(info["viol"])
        fallback.append(info.get("fallback", 0))
        measured.append(meas)
        trs.append(info["t_remaining"])
        cold = info["plan"] if cold is None else cold
    return ClosedLoop(dt * np.arange(n + 1), np.array(xs), np.array(taus), taken, viol, fallback, measured, trs,
                      cold)


def qp_conditioning(low: LoweredNmpc, x0=None, t_final: float | None = None) -> dict:
    """The condition number of every QP's Hessian along the closed loop from ``x0`` (default: the design's) to
    ``t_final`` (default: the design's), at the default gains, and the QP answers projected back onto their
    bounds (qrqp's "success" outside its box, issue 19 section 2): max and median of cond(H) (2-norm, numpy)
    over the QPs, the bound the design's form promises (``1 + (rho + eps) / mu`` for the whitened QP, None for
    the plain one), and the answers projected among the first sample's (cold) QPs and the later ones."""
    d = low.design
    qps = []
    run = closed_loop(low, d.x0 if x0 is None else x0, d.t_final if t_final is None else t_final,
                      on_qp=lambda h, viol: qps.append((None if h is None else float(np.linalg.cond(h.full())),
                                                        viol)))
    conds = [c for c, _ in qps if c is not None]
    cold = min(run.taken[0] + 1, d.cold_iterations)  # the first sample's QPs: they stop at the first refused
    g = d.default_gains
    bound = 1 + (g["rho"] + g["eps"]) / g["mu"] if d.qp_form == "whitened" else None

    def projected(rows):
        return sum(1 for _, v in rows if v is not None and v > 1e-9)

    return {"design": d.name, "qp_form": d.qp_form, "qps": len(qps), "cond_max": max(conds),
            "cond_median": float(np.median(conds)), "bound": bound, "cold_qps": cold,
            "projected_cold": projected(qps[:cold]), "projected_later": projected(qps[cold:]),
            "refused": sum(1 for _, v in qps if v is None)}

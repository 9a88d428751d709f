"""An NMPC design as a value: a minimum-time optimal control problem on the plant, solved in real time.

Each sample the controller solves, approximately, the free-final-time problem

    minimise  Tr + (rho/2) |x_N|^2 + (eps/2) sum_k |tau_k / tau_max|^2
    subject   x_0 = x (measured),  x_{k+1} = RK4(x_k, tau_k, h_k),  |tau_k,i| <= tau_max,  0 <= Tr <= t_cap,

with h_0 = dt (the sample the first input is held for) and h_k = Tr / (N - 1)
for the N - 1 later intervals: Tr is the time the plan needs after this sample.
The plant's own dynamics and input map give x' (tau is the physical input).

Why this shape. A quadratic tracking cost is myopic here: over any horizon it is
cheaper to cancel the actuated rates x1, x2 and leave x3, which only their
product moves, so the body never comes to rest. Minimum time is the objective
the job has. A hard terminal constraint x_N = 0 makes the linearised problem
degenerate near the origin (the linearisation cannot move x3 when x1 = x2 = 0);
the terminal least-squares term instead trades time against the end error, so
the plan ends at |x_N| of the order of 1 / (rho |x'|) and Tr shrinks to 0 there
without a degenerate constraint.

Written as plain arithmetic over what is passed in, like the plant and the
laws: `design.rti` builds the real-time iteration (one Gauss-Newton QP per
sample, CasADi's ``qrqp``) from these functions. The decision vector is
w = (tau_0, ..., tau_{N-1}, Tr); the states follow from it by the shooting map
(single shooting), so the QP has bounds only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from . import functions as _fn
from .errors import DesignError
from .fallback import Fallback
from .kind import PRECISIONS, precision_refusal
from .plant import Plant
from .rigid_body import rigid_body
from .rules import Rule
from .settle import SETTLE_TOL, Settle, settled_mask
from .spec import Gain
from .vector import RunTimeVector

__all__ = ["Nmpc", "NMPC_CLAIMS", "Layout", "QP_FORMS", "QP_SOLVERS", "COND_MAX", "RHO_OVER_MU", "Settle", "SETTLE_TOL",
           "input_time_scale", "settled_mask"]

#: The claims an NMPC design makes (design.nmpc_claims decides them); ``no-spin-up`` needs a fallback.
NMPC_CLAIMS = ("torque-bound", "closed-loop-time", "no-spin-up")

#: The largest terminal weight per unit of damping, rho / mu, the gains of a plain QP may take. Its Hessian
#: is J_r'J_r + mu I, J_r carrying sqrt(rho) times the plan's sensitivities, so its condition number grows
#: as rho / mu (measured 4.6e7 to 8.8e7 along nmpc-detumble's run at rho / mu = 1e10). On
#: nmpc-detumble-m4f in the plain form (its QP before it was whitened) from x0 (30 s): rho / mu = 1e12
#: settles (rho = 1e8, mu = 1e-4: 20.6 s; rho = 1e10, mu = 1e-2: 27.8 s), 1e13 and above does not (rho = 1e9:
#: |x| = 1.28 at 30 s; rho = 1e10: 1.54; rho = 1e12: 0.69), whatever rho itself (rho = 1e12, mu = 1e2 settles
#: in 23.2 s). A numerical bound, conservative where eps / tau_max^2 also damps the inputs (mu = 1e-14 at
#: rho = 1e6 settles too).
RHO_OVER_MU = 1e12

#: How the Gauss-Newton QP is posed (`Nmpc.qp_form`):
#:
#: - ``plain``: in the plan's own units (N m, s), the terminal residual sqrt(rho) (x_N - set point). Its
#:   Hessian's condition number grows as rho / mu (1e8 on nmpc-detumble at rho = 1e6, mu = 1e-4);
#: - ``whitened``: the step in scaled variables (each input over tau_max, Tr over ``time_unit``) and the
#:   terminal error measured in the metric of its own sensitivity: with A = d(x_N)/d(step) and
#:   L L' = A A' + ``terminal_floor`` I (Cholesky), the residual sqrt(rho) L^-1 (x_N - set point), whose
#:   Jacobian sqrt(rho) L^-1 A has orthonormal rows up to the floor. The Hessian is then rho P + eps E + mu I
#:   with P a projection (eigenvalues in [0, 1]) and E the inputs' identity, so cond(H) <= 1 + (rho + eps) / mu
#:   exactly, whatever the state, the plan or the body: the bound a single-precision solve needs (issue 19).
QP_FORMS = ("plain", "whitened")
#: The QP solvers a design may name (`Nmpc.qp_solver`).
QP_SOLVERS = ("qrqp", "daqp")

#: The largest condition number of the whitened QP's Hessian the gains may give (the rule rho + eps <=
#: (COND_MAX - 1) mu): float's 6e-8 relative precision then leaves about three correct digits in the solve.
COND_MAX = 1e4



@dataclass(frozen=True)
class Layout:
    """Where each block of the decision vector w = (tau_0, ..., tau_{N-1}, Tr) lives."""

    nx: int
    nu: int
    N: int

    @property
    def nw(self) -> int:
        return self.nu * self.N + 1

    @property
    def tr(self) -> int:
        """Index of Tr in w."""
        return self.nw - 1

    def split(self, w):
        """(U, Tr): the inputs of each interval and the remaining time."""
        U = [[w[self.nu * k + i] for i in range(self.nu)] for k in range(self.N)]
        return U, w[self.tr]


@dataclass(frozen=True)
class Nmpc(RunTimeVector):
    """A real-time-iteration NMPC of minimum time, with its sizes, gains and iteration caps.

    Parameters
    ----------
    name, description : identifier and one line.
    horizon : N, the shooting intervals (the first of length dt, the rest of Tr / (N - 1)).
    gains : run-time parameters after the plant's: ``tau_max`` (the input bound, a hard constraint
        of the QP and a clip of the output; its default is the plant's `Input.bound` when its inputs declare
        one, the same for every input, and the gain's own default when they declare none: a planner needs a
        bound), ``rho`` (terminal weight), ``mu`` (damping of the QP step),
        ``eps`` (input regularisation) and ``t_guess`` (the cold start's guess of the time needed).
    cold_iterations : Gauss-Newton QPs on the first sample (from the cold guess).
    cold_retry : when the cold plan's predicted end misses the set point by more than ``cold_miss`` (inf-norm,
        the state's units), the first sample makes its QPs once more, from the cold guess with its Tr times this
        (at most ``t_cap``), and keeps the plan that misses less (the retry's only if its first QP is taken). From
        a guess below the minimum time, exact QPs (DAQP) can end on a short plan that misses rest, or alternate
        between two (qrqp's answers outside their box, projected, happened to push such plans out). 1: never.
    cold_miss : the miss above which the cold start is retried (with ``cold_retry`` > 1); > 0.
    iterations : QPs on every later sample (1: the real-time iteration).
    qp_max_iter : the cap on the QP solver's active-set iterations per QP.
    qp_solver : the QP solver the generated C and the reference call, one of `QP_SOLVERS` ("qrqp": CasADi's
        active-set qrqp, generated by CasADi with the rest; "daqp": DAQP 0.5.1 compiled from its sources,
        `design.qp_daqp`, whose answers called solved lie inside their box, which qrqp's do not always).
    qp_form : how the QP is posed, one of `QP_FORMS` ("plain": the plan's units and |x_N|; "whitened":
        scaled steps and the terminal error in the metric of its own sensitivity, cond(H) <= 1 + (rho + eps)
        / mu by construction; the gains rho and mu mean each form's own weights).
    time_unit : the whitened QP's unit of Tr's step, s.
    terminal_floor : the whitened metric's floor, added to A A' before its Cholesky factor: where the plan
        cannot move the end state in some direction (x1 = x2 = 0 leaves x3 fixed to first order) the metric
        weighs that direction by 1 / sqrt(terminal_floor) instead of without bound. Units of x_N squared.
    qp_tol : the QP solver's tolerance: qrqp's primal and dual (``constr_viol_tol``, ``dual_inf_tol``), DAQP's
        primal (``primal_tol``): 1e-8 for a double-precision target, about 1e-5 to 1e-4 for single precision
        (float cannot meet 1e-8).
    precisions : the C builds the design is validated for; the generated C refuses to compile in
        another (the float build of nmpc-detumble takes other QP steps and does not settle).
    t_cap : upper bound on Tr in seconds (keeps the QP bounded).
    tr_step : the most one QP may change Tr, in seconds (a trust region).
    sample : the sample period the design is tuned for (dt of the harness and benchmarks), s.
    target : the hardware the sizes are chosen for, said in the header.
    fallback : a `design.fallback.Fallback`: the verified law the step's monitor hands the actuators
        to when the plan fails its checks (None: no monitor, and no claim ``no-spin-up``).
    time_scale : ``(x, q, tau_max) -> T``, the time the steering needs from x, estimated from the plant's
        parameters q (name -> value) and the bound, plain arithmetic (`design.rigid_body.rigid_body_time_scale`):
        the cold plan's remaining time is T, at most the gain ``t_guess``, so that a changed bound or body needs
        no retuning. None: `rbsteer mintime`'s own first estimate, twice the time to cancel the first nu states'
        offsets from the set point at full input (`input_time_scale`).
    settle : `Settle` groups covering the state in order: when the plant counts as arrived (claim
        ``closed-loop-time``, the benchmarks), measured from the set point. None: the whole state, |x| <
        `SETTLE_TOL`.
    setpoint : the state the plan steers to and holds (None: rest at the origin). It must be one the plant can
        hold: an equilibrium of x' = f(x) + G(x) u for some input within the bound, at the plant's parameters
        (refused at construction otherwise); the terminal term is then (rho/2) |x_N - setpoint|^2.
    claims : ids from `NMPC_CLAIMS` (None: all that apply).
    """

    name: str
    description: str
    horizon: int = 40
    gains: tuple = ()
    cold_iterations: int = 30
    cold_retry: float = 1.0
    cold_miss: float = 1e-2
    iterations: int = 1
    qp_max_iter: int = 100
    qp_solver: str = "qrqp"
    qp_tol: float = 1e-8
    qp_form: str = "plain"
    time_unit: float = 1.0
    terminal_floor: float = 1e-6
    precisions: tuple = ("double",)
    t_cap: float = 100.0
    tr_step: float = 1.0
    sample: float = 0.2
    plant: Plant = field(default_factory=rigid_body)
    x0: tuple | None = None
    t_final: float = 30.0
    claims: tuple | None = None
    target: str = "host"
    fallback: Fallback | None = None
    time_scale: Callable | None = None
    settle: tuple | None = None
    setpoint: tuple | None = None
    notes: str = ""
    source: str = field(default="", compare=False)

    #: What the CLI, the ledger and the code generator ask of every design.
    paper = None
    xi_names = ()

    def __post_init__(self):
        _validate(self)

    @property
    def decide_cost(self) -> float:
        """Its claims' work against a closed-form design's (about 1), to start the longest first: the samples
        its closed loops run (`closed-loop-time`'s four starts to t_final, `no-spin-up`'s three 60 s soaks)
        times the horizon, over 9,000 (nmpc-reorient: 4.7, and 4.7 s measured; nmpc-detumble 3.3 and 2.6 s)."""
        from .nmpc_claims import SOAK_T

        return (4 * self.t_final + 3 * SOAK_T) / self.sample * self.horizon / 9000

    def decide_claims(self) -> list:
        """Its claims, decided by `design.nmpc_claims` on the real-time iteration's closed loop."""
        from .nmpc_claims import nmpc_claims

        return nmpc_claims(self)

    def precision_refusal(self, real: str) -> str | None:
        return precision_refusal(self, real)

    def symbolic_content(self) -> list:
        """Its fallback's storage, outputs and law on symbols; the rest of its problem is the code of this
        module (hashed with the checks) on its values."""
        if self.fallback is None:
            return []
        import sympy as sp

        x = list(self.plant.sympy_states())
        q = {n: sp.Symbol(n, real=True) for n in self.plant.param_names}
        fb = self.fallback
        return [fb.storage(x, q), list(fb.outputs(x, q)),
                fb.law(x, q, sp.Symbol("tau_max", positive=True), sp.Symbol("dt", positive=True))]

    @property
    def target_state(self) -> tuple:
        """The state the plan steers to: the set point, or the origin (rest)."""
        return tuple(self.setpoint) if self.setpoint is not None else (0.0,) * self.plant.nx

    @property
    def layout(self) -> Layout:
        return Layout(self.plant.nx, self.plant.nu, self.horizon)

    @property
    def param_names(self) -> tuple:
        return self.plant.param_names + self.gain_names

    @property
    def gain_rules(self) -> tuple:
        """What the gains mean together, checked by params_set and every step as the plant's rules are:

        - ``t_guess <= t_cap`` (exact): the cold plan's remaining time must lie within its own bounds
          [0, t_cap]; above, the first QP's bounds on the step of Tr cross (lbx = -tr_step > ubx =
          t_cap - t_guess), every QP is refused and every step applies the cold guess's torque, OK;
        - the QP's conditioning. Plain form: ``rho <= RHO_OVER_MU * mu`` (numerical, `RHO_OVER_MU`): the
          damping keeps the Hessian conditioned enough for the double-precision solve to steer. Whitened
          form: ``rho + eps <= (COND_MAX - 1) mu`` (exact): cond(H) <= 1 + (rho + eps) / mu <= `COND_MAX`.
        """
        t_guess = Rule(("t_guess",), "<=", (), "the cap on the remaining time",
                       "the cold plan starts above t_cap, so every QP is infeasible and refused",
                       const=float(self.t_cap))
        if self.qp_form == "whitened":
            return (t_guess, Rule(("rho", "eps"), "<=", ("mu",), "the QP's conditioning",
                                  f"the QP's Hessian may have a condition number above {COND_MAX:g}, too many for "
                                  "a single-precision solve", scale=COND_MAX - 1))
        return (t_guess, Rule(("rho",), "<=", ("mu",), "the QP's conditioning",
                              "the QP's Hessian J'J + mu I is too ill-conditioned for its solve to steer",
                              scale=RHO_OVER_MU))

    def qp_scale(self, p) -> list:
        """The unit of each variable of the QP's step: 1 in the plain form; tau_max for each input and
        ``time_unit`` for Tr in the whitened form (the step the QP solves for is dw / scale)."""
        lay = self.layout
        if self.qp_form != "whitened":
            return [1.0] * lay.nw
        _, g = self._split_p(p)
        return [g["tau_max"]] * (lay.nu * lay.N) + [self.time_unit]

    # -- the optimal control problem, as plain arithmetic on w, x, p, dt ----------------------------

    def _split_p(self, p):
        pl = self.plant
        base = dict(zip(pl.param_names, p[:len(pl.params)]))
        gains = dict(zip(self.gain_names, p[len(pl.params):]))
        return base, gains

    def ode(self, x, tau, p):
        """x' of the plant for the physical input tau, the parameter vector p (plant's, then gains)."""
        base, _ = self._split_p(p)
        u = self.plant.normalised(list(tau), base)
        return list(self.plant.dynamics(list(x), u, self.plant.evaluate(base)))

    def rk4(self, x, tau, h, p):
        """One RK4 step of h with tau held: the shooting map."""
        k1 = self.ode(x, tau, p)
        k2 = self.ode([a + h / 2 * b for a, b in zip(x, k1)], tau, p)
        k3 = self.ode([a + h / 2 * b for a, b in zip(x, k2)], tau, p)
        k4 = self.ode([a + h * b for a, b in zip(x, k3)], tau, p)
        return [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]

    def intervals(self, Tr, dt) -> list:
        """The N interval lengths: dt, then N - 1 of Tr / (N - 1)."""
        return [dt] + [Tr / (self.horizon - 1)] * (self.horizon - 1)

    def rollout(self, w, x, p, dt, step=None) -> list:
        """The node states x_0 = x, ..., x_N of the plan w, by the shooting map (single shooting).

        ``step(x, tau, h, p)`` is the shooting map, `rk4` by default; code generation passes
        `rk4` wrapped in one CasADi Function, so the C calls it N times instead of inlining N copies.
        """
        step = step or self.rk4
        U, Tr = self.layout.split(w)
        X = [list(x)]
        for k, h in enumerate(self.intervals(Tr, dt)):
            X.append(step(X[k], U[k], h, p))
        return X

    def terminal_error(self, w, x, p, dt, step=None) -> list:
        """x_N - the set point (x_N itself when the plan steers to rest)."""
        x_end = self.rollout(w, x, p, dt, step)[-1]
        if self.setpoint is not None:
            x_end = [v - r for v, r in zip(x_end, self.setpoint)]
        return x_end

    def regularisation(self, w, p) -> list:
        """sqrt(eps) tau_k / tau_max, the input regularisation's residuals."""
        _, g = self._split_p(p)
        U, _ = self.layout.split(w)
        return [_fn.sqrt(g["eps"]) * v / g["tau_max"] for u in U for v in u]

    def residuals(self, w, x, p, dt, step=None) -> list:
        """r(w) with objective Tr + |r|^2 / 2: sqrt(rho) (x_N - the set point), then sqrt(eps) tau_k / tau_max
        (the plain form's; the whitened form measures the first block in its own metric, `design.rti`)."""
        _, g = self._split_p(p)
        return ([_fn.sqrt(g["rho"]) * v for v in self.terminal_error(w, x, p, dt, step)]
                + self.regularisation(w, p))

    def objective(self, w, x, p, dt, step=None):
        """Tr + (rho/2)|x_N|^2 + (eps/2) sum |tau_k/tau_max|^2."""
        _, Tr = self.layout.split(w)
        return Tr + sum(r * r for r in self.residuals(w, x, p, dt, step)) / 2

    def bounds(self, p) -> tuple:
        """(lower, upper) bounds on w: |tau| <= tau_max, 0 <= Tr <= t_cap."""
        _, g = self._split_p(p)
        lay, T = self.layout, g["tau_max"]
        return [-T] * (lay.nu * lay.N) + [0.0], [T] * (lay.nu * lay.N) + [self.t_cap]

    def output(self, tau0, p) -> list:
        """The torque applied: tau_0 clipped to [-tau_max, tau_max] (the bound holds by construction)."""
        _, g = self._split_p(p)
        T = g["tau_max"]
        return [_fn.clip(v, T) for v in tau0]

    def cold_guess(self, x, p, dt) -> list:
        """The first sample's starting plan: full input against the first nu states' offsets from the set point
        (the actuated rates of the rigid body, the attitude on the actuated axes of the attitude plant), reversing as a
        cosine over the plan (as `rbsteer mintime` starts), and its remaining time: the design's
        ``time_scale`` of x, the plant and the bound (`input_time_scale` without one), at least dt and at most
        ``t_guess``."""
        base, g = self._split_p(p)
        lay = self.layout
        T = g["tau_max"]
        ref = self.target_state
        U = [-T * _fn.sign(x[i] - ref[i]) * math.cos(math.pi * k / lay.N) for k in range(lay.N) for i in range(lay.nu)]
        if self.time_scale is None:
            scale = input_time_scale(self.plant, [a - b for a, b in zip(x, ref)], base, T)
        else:
            scale = self.time_scale(list(x), self.plant.evaluate(base), T)
        return U + [_fn.clip(_fn.fmax(scale, dt), g["t_guess"])]


def input_time_scale(plant, offset, base, tau_max):
    """Twice the time to cancel the first nu states' offsets at full input, max_i 2 |offset_i| / |u_i(tau_max)|
    (`rbsteer mintime`'s first estimate; plain arithmetic): on the rigid body the actuated rates, elsewhere a
    heuristic. ``base``: the plant's parameter values by name."""
    rates = plant.normalised([tau_max] * plant.nu, base)
    out = 0.0
    for i, u in enumerate(rates):
        out = _fn.fmax(out, 2 * _fn.abs_(offset[i]) / _fn.abs_(u))
    return out


def _validate(d: Nmpc) -> None:
    where = f"design {d.name!r}"
    if not isinstance(d.name, str) or not d.name or any(c.isspace() for c in d.name):
        raise DesignError(f"design name {d.name!r} must be a non-empty string without spaces")
    if not isinstance(d.plant, Plant):
        raise DesignError(f"{where}: plant must be a Plant, got {type(d.plant).__name__}")
    if d.x0 is None:
        object.__setattr__(d, "x0", tuple(d.plant.x0) if d.plant.x0 is not None else (0.0,) * d.plant.nx)
    for what, n, least in (("horizon", d.horizon, 2), ("cold_iterations", d.cold_iterations, 1),
                           ("iterations", d.iterations, 1), ("qp_max_iter", d.qp_max_iter, 1)):
        if not isinstance(n, int) or isinstance(n, bool) or n < least:
            raise DesignError(f"{where}: {what} must be an integer >= {least}, got {n!r}")
    need = {"tau_max", "rho", "mu", "eps", "t_guess"}
    have = {g.name for g in d.gains}
    if have != need or len(d.gains) != len(need):
        raise DesignError(f"{where}: an NMPC design has the gains {sorted(need)}, got {sorted(have)}")
    for g in d.gains:
        if not (isinstance(g, Gain) and g.positive and g.default > 0):
            raise DesignError(f"{where}: gain {g!r} must be a positive Gain with a default > 0")
    pl = d.plant
    taken = {**{n: "parameter" for n in pl.param_names}, **{n: "derived parameter" for n in pl.derived_names},
             **{n: "state" for n in pl.state_names}, **{n: "input" for n in pl.input_names},
             **{n: "input command" for n in pl.command_names}}
    clash = [g.name for g in d.gains if g.name in taken]
    if clash:
        n = clash[0]
        raise DesignError(f"{where}: the gain {n!r} has the name of the plant's {taken[n]} {n!r} (plant "
                          f"{pl.name}); the C's run-time vector holds both: rename the plant's {taken[n]}")
    bounds = {i.name: i.bound for i in pl.inputs if i.bound is not None}
    if bounds:
        if len(bounds) != pl.nu or len(set(bounds.values())) != 1:
            raise DesignError(f"{where}: an NMPC design bounds every input by one tau_max; the plant's inputs "
                              f"are bounded {', '.join(f'{k} <= {v:g}' for k, v in bounds.items()) or 'unevenly'}"
                              f"{'' if len(bounds) == pl.nu else ' and the others not at all'}: give every input "
                              "the same bound, or scale the inputs so that they share one")
        bound = float(next(iter(bounds.values())))
        object.__setattr__(d, "gains", tuple(dataclasses.replace(g, default=bound) if g.name == "tau_max" else g
                                             for g in d.gains))
    if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0
               for v in (d.t_cap, d.tr_step, d.sample, d.t_final, d.qp_tol, d.time_unit, d.terminal_floor)):
        raise DesignError(f"{where}: t_cap, tr_step, sample, t_final, qp_tol, time_unit and terminal_floor must be "
                          "finite and > 0")
    if not (isinstance(d.cold_retry, (int, float)) and math.isfinite(d.cold_retry) and d.cold_retry >= 1):
        raise DesignError(f"{where}: cold_retry must be a finite number >= 1, got {d.cold_retry!r}")
    if not (isinstance(d.cold_miss, (int, float)) and math.isfinite(d.cold_miss) and d.cold_miss > 0):
        raise DesignError(f"{where}: cold_miss must be a finite number > 0, got {d.cold_miss!r}")
    if d.qp_solver not in QP_SOLVERS:
        raise DesignError(f"{where}: qp_solver must be one of {', '.join(QP_SOLVERS)}, got {d.qp_solver!r}")
    if d.qp_form not in QP_FORMS:
        raise DesignError(f"{where}: qp_form must be one of {', '.join(QP_FORMS)}, got {d.qp_form!r}")
    defaults = dict(zip(d.gain_names, (g.default for g in d.gains)))
    for r in d.gain_rules:
        if not r.holds(defaults):
            raise DesignError(f"{where}: the default gains break a rule: {r.violation(defaults, subject='gains')}")
    if d.fallback is not None and not isinstance(d.fallback, Fallback):
        raise DesignError(f"{where}: fallback must be a design.fallback.Fallback or None, got "
                          f"{type(d.fallback).__name__}")
    if d.claims is None:
        object.__setattr__(d, "claims", tuple(c for c in NMPC_CLAIMS if c != "no-spin-up" or d.fallback))
    if "no-spin-up" in d.claims and d.fallback is None:
        raise DesignError(f"{where}: claim 'no-spin-up' needs a fallback (design.fallback.Fallback)")
    bad = [c for c in d.claims if c not in NMPC_CLAIMS]
    if bad or "torque-bound" not in d.claims:
        raise DesignError(f"{where}: an NMPC design claims from {list(NMPC_CLAIMS)}, with 'torque-bound' "
                          f"(the requirement); got {list(d.claims)}")
    if not d.precisions or any(r not in PRECISIONS for r in d.precisions):
        raise DesignError(f"{where}: precisions must name 'double' and/or 'float', got {d.precisions!r}")
    if len(d.x0) != d.plant.nx:
        raise DesignError(f"{where}: x0 must have {d.plant.nx} components, got {len(d.x0)}")
    if isinstance(d.setpoint, list):
        object.__setattr__(d, "setpoint", tuple(d.setpoint))
    if d.setpoint is not None:
        _check_setpoint(d, where)
    if d.settle is None:
        object.__setattr__(d, "settle", (Settle(d.plant.nx, SETTLE_TOL, f"|x| < {SETTLE_TOL:g}"),))
    if (not isinstance(d.settle, tuple) or not all(_group_ok(g) for g in d.settle)
            or sum(g.size for g in d.settle) != d.plant.nx):
        raise DesignError(f"{where}: settle must be a tuple of design.settle.Settle groups of sizes >= 1 that add up "
                          f"to the plant's {d.plant.nx} states, each with a finite tolerance > 0")


def _group_ok(g) -> bool:
    """A `Settle` group of a positive integer size and a finite tolerance > 0 (a Python number: the C reads it)."""
    return (isinstance(g, Settle) and isinstance(g.size, int) and not isinstance(g.size, bool) and g.size > 0
            and isinstance(g.tol, (int, float)) and not isinstance(g.tol, bool) and math.isfinite(g.tol)
            and g.tol > 0)


def _least_peak(G, b, tau0):
    """The holding input of least peak, min max_i |tau_i| subject to G tau = b, by IPOPT over tau0 + (null space)
    (the bound is per input, and the least-norm solution of a redundant map is not the least peak); tau0 when
    IPOPT does not converge."""
    import casadi as ca
    import numpy as np

    _, sv, vt = np.linalg.svd(G)
    null = vt[int(np.sum(sv > 1e-12 * sv.max(initial=1.0))):].T
    z, t = ca.SX.sym("z", null.shape[1]), ca.SX.sym("t")
    tau = ca.DM(tau0) + ca.DM(null) @ z
    solver = ca.nlpsol("least_peak", "ipopt", {"x": ca.vertcat(z, t), "f": t, "g": ca.vertcat(t - tau, t + tau)},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}})
    sol = solver(x0=np.zeros(null.shape[1] + 1), lbg=0.0)
    if not solver.stats()["success"]:
        return tau0
    return np.asarray(ca.Function("tau", [z], [tau])(sol["x"][:null.shape[1]])).ravel()


def _check_setpoint(d: Nmpc, where: str) -> None:
    """Refuse a set point the plant cannot hold: x' = f(x) + G(x) tau = 0 has no solution tau within the bound, at
    the plant's parameters (least squares on the affine map tau -> x', its residual and the bound checked)."""
    import numpy as np

    pl = d.plant
    ref = d.setpoint
    if (not isinstance(ref, tuple) or len(ref) != pl.nx
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in ref)):
        raise DesignError(f"{where}: setpoint must be a tuple of {pl.nx} finite numbers "
                          f"({', '.join(pl.state_names)}), got {ref!r}")
    p = list(d.vector_defaults)
    f0 = np.array([float(v) for v in d.ode(list(ref), [0.0] * pl.nu, p)])
    G = np.column_stack([np.array([float(v) for v in d.ode(list(ref), list(e), p)]) - f0 for e in np.eye(pl.nu)])
    tau, *_ = np.linalg.lstsq(G, -f0, rcond=None)  # the least-norm holding input
    if G.shape[1] > np.linalg.matrix_rank(G) and float(np.abs(tau).max(initial=0.0)) > d.default_gains["tau_max"]:
        tau = _least_peak(G, -f0, tau)  # redundant inputs: another holding input may lie within the box
    miss = f0 + G @ tau
    scale = 1.0 + float(np.abs(f0).max()) + float(np.abs(G).max()) * float(np.abs(tau).max(initial=0.0))
    state = ", ".join(f"{n} = {v:g}" for n, v in zip(pl.state_names, ref))
    if float(np.abs(miss).max()) > 1e-9 * scale:
        moving = ", ".join(f"{n}' = {v:.6g}" for n, v in zip(pl.state_names, miss) if abs(v) > 1e-9 * scale)
        raise DesignError(f"{where}: the plant cannot hold the set point ({state}): whatever the inputs, "
                          f"{moving} there")
    bound = d.default_gains["tau_max"]
    if float(np.abs(tau).max(initial=0.0)) > bound:
        need = ", ".join(f"{n} = {v:.6g}" for n, v in zip(pl.input_names, tau))
        raise DesignError(f"{where}: holding the set point ({state}) takes {need}, beyond the bound tau_max = "
                          f"{bound:g}")

"""A verified fallback for an NMPC design, and the monitor in its step that switches to it.

Today's "OK" from a real-time iteration only says that the torque is finite and
within its bound; a plan built on a wrong model (a body whose j1 - j2 has the
other sign, a state the linearisation cannot move) can steer the body faster
while every step says OK. The anchor is VeriPhy/ModelPlex: a monitor in the
executable checks the controller against what was verified and, when a check
fails, hands the actuators to a law whose safety is proved.

The law: per-axis saturated damping of the plant's passive outputs y,

    tau_i = -clip(c_i y_i, tau_max),   c_i = beta m_i / dt,

for a storage function E of the plant with E' = sum_i tau_i y_i along the
dynamics, whatever the other terms (for the rigid body E = (j1 x1^2 + j2 x2^2 +
j3 x3^2) / 2, y = (x1, x2): the gyroscopic terms do no work). Then E' = -sum_i
y_i clip(c_i y_i, tau_max) <= 0: the energy cannot increase while the fallback
acts, on every body (the identity holds for every inertia). The rate gain is
scaled by the sample: m_i is the model's inertia on the axis, so unsaturated the
law removes the fraction beta of y_i in one sample, where a fixed gain would
overshoot at a long sample or a large bound (on a body of inertia j_i, y_i ->
(1 - beta m_i / j_i) y_i with the torque held: it never reverses y_i while the
model's m_i is below j_i / beta, twice the body's at beta = 0.5). Claim
``no-spin-up`` (`design.nmpc_claims`) proves both steps exactly and checks the
switching over a soak.

The monitor (the same CasADi Function in the C and in `design.rti.NmpcReference`):
the fallback takes over, and stays until the controller is initialised again, on
the first sample where

1. every QP was refused on ``refused_samples`` samples running (the plan is stale);
2. the plan's remaining time Tr is outside [0, t_cap];
3. the storage E(x) of the measured state exceeds ``energy_ratio`` times the cold plan's
   energy envelope, the largest E over the states it predicts (a minimum-time plan may
   raise E on the way, and predicts how far: on nmpc-detumble's model body the peak of
   the run is within 1.1 times the cold plan's on 40 starts of the flight world, and
   above 1.25 times only on runs that do not settle);
4. the plan misses its own deadline: its remaining time Tr exceeds both ``rest_time``
   and what is left of ``deadline_ratio`` times the cold plan's Tr since the cold start
   (a plan the body follows keeps t + Tr near its cold value; on a body whose j1 - j2
   has the other sign from the model's, t + Tr grows without end);
5. the plan is late by ``harm_deadline_ratio`` (with Tr above ``rest_time``) while the
   energy is above its value at the cold start: a late plan that is not harming the
   body is left to finish, one that is pumping energy in is not.

6. (a fallback with a `Coupling`) the body contradicts the model: the unactuated state's
   coefficient, estimated in flight by least squares from the measured samples (x_k' = theta
   phi(x) on the plant, so x_k(t+dt) - x_k(t) ~ theta dt (phi(t) + phi(t+dt)) / 2), is below
   ``Coupling.ratio`` times the model's theta in the model's sign, once the regressor has
   excited the estimate (the sum of the (dt phi)^2 at least ``Coupling.excitation``). For the
   rigid body theta is J12 = (j1 - j2)/j3: a body whose J12 is near 0 or of the other sign
   cannot be steered by the plan, which then pumps energy into x3.

With a `Coupling` the law also drains the unactuated state, still without doing work:

    tau = alpha (-c(x) o y + g(x) S y),   S = [[0, -1], [1, 0]],

g any real function (S is skew, so y' S y = 0: the turn does no work), c_i(x) = (beta_slow +
(beta - beta_slow) w(x)) m_i / dt with w in [0, 1] the share of the storage in the outputs, and
alpha = tau_max / max(|raw_1|, |raw_2|, tau_max) in (0, 1] the one factor that brings the vector
inside the bound. So E' = -alpha sum_i c_i
y_i^2 <= 0 for every g, every inertia and every state: the same proof as the plain damping's.
The turn holds (x1, x2) on the diagonal where x3' = J12 x1 x2 drains x3 (J12's sign the in-flight
estimate's once excited, else the model's), cancelling the gyroscopic turn of the model; the slow
damping while x3 holds most of the storage lets the storage flow out of x3 before it is taken out.

The thresholds trade a spin-up stopped against a run that would have settled handed
over; `harness.nmpc_soak` measures both (docs/nmpc.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from . import functions as _fn
from .errors import DesignError

__all__ = ["Coupling", "Fallback", "RIGID_BODY_COUPLING", "rigid_body_fallback"]

#: The floor of the denominators the turning law divides by (a normal number in float and in double).
FLOOR = 1e-30


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Coupling:
    """How the plant moves a state the inputs do not reach, for the monitor's in-flight check and the turning law.

    state : the index k of the unactuated state.
    regressor : ``x -> phi``: on the plant x_k' = theta(q) phi(x), whatever the inputs (claim ``no-spin-up``
        proves the identity).
    coefficient : ``q -> theta``, the model's.
    residual : ``(x, q) -> R``, the part of the storage in x_k, which damping the outputs cannot take out.
    turn : ``(x, q, s, c, rate) -> g``, the turn of `Fallback.compose` that brings the outputs where
        s phi x_k < 0, so that x_k drains (s the sign of theta to steer by, c the damping gains, rate in 1/s).
    ratio : rule 6 trips when the estimate is below this times theta (in theta's sign), once excited.
    excitation : the sum of (dt phi)^2 from which the estimate is trusted.
    slow_fraction : beta_slow, the damping's fraction while x_k holds the storage, in (0, fraction].
    turn_rate : the rate, 1/s, at which the turn brings the outputs to the draining diagonal.
    text, regressor_text, coefficient_text : in words, for the header and the claim.
    """

    state: int
    regressor: Callable
    coefficient: Callable
    residual: Callable
    turn: Callable
    regressor_text: str
    coefficient_text: str
    ratio: float = 0.25
    excitation: float = 1e-3
    slow_fraction: float = 0.01
    turn_rate: float = 3.0

    @property
    def rule_text(self) -> str:
        """Rule 6 in words."""
        k = self.state + 1
        return (f"the body contradicts the model: x{k}' = theta {self.regressor_text} with theta = "
                f"{self.coefficient_text}, estimated in flight by least squares from the measured samples, is below "
                f"{self.ratio:g} times the model's theta in its sign once the sum of (dt {self.regressor_text})^2 "
                f"reaches {self.excitation:g}")

    def __post_init__(self):
        for what, v, lo, hi in (("ratio", self.ratio, 0, 1), ("excitation", self.excitation, 0, math.inf),
                                ("slow_fraction", self.slow_fraction, 0, 1),
                                ("turn_rate", self.turn_rate, 0, math.inf)):
            if not (_number(v) and lo < v <= hi):
                raise DesignError(f"fallback coupling {what} must be finite and in ({lo:g}, {hi:g}], "
                                  f"got {v!r}")



@dataclass(frozen=True)
class Fallback:
    """Saturated damping of a plant's passive outputs, with the monitor's thresholds.

    storage : ``(x, q) -> E``, q the plant's parameter values by name (a dict): the energy.
    outputs : ``(x, q) -> y``, one per input: along the plant, E' = sum_i tau_i y_i.
    inertia : ``q -> m``, one per input: the model's inertia behind each passive output (y_i' = tau_i / m_i
        + terms the input does not enter).
    fraction : beta, the fraction of y_i the unsaturated law removes in one sample, in (0, 1].
    refused_samples : samples running with every QP refused before the fallback takes over.
    energy_ratio : E(x) above this times the cold plan's energy envelope hands over to the fallback.
    deadline_ratio : Tr above this times the cold plan's Tr, less the time since, hands over (when Tr >
        rest_time).
    harm_deadline_ratio : the same, a shorter deadline, that hands over only while E(x) is above its value
        at the cold start.
    rest_time : a plan needing at most this long, s, is at rest for the deadline rules.
    cases : the runs claim ``no-spin-up`` checks the switching on, each (x0, the true body's factors on the
        model's parameters, the measurement noise's standard deviation, seed); None: the rigid body's
        (`design.nmpc_claims.SOAK`).
    coupling : a `Coupling` (two outputs): the in-flight check of rule 6 and the law that turns as it damps;
        None: neither, the plain saturated damping.
    storage_text, outputs_text, inertia_text : the three in words, for the header and the claim.
    """

    storage: Callable
    outputs: Callable
    storage_text: str
    outputs_text: str
    inertia_text: str = ""
    inertia: Callable = None
    fraction: float = 0.5
    refused_samples: int = 5
    energy_ratio: float = 1.25
    deadline_ratio: float = 3.0
    harm_deadline_ratio: float = 1.5
    rest_time: float = 10.0
    cases: tuple | None = None
    coupling: Coupling | None = None

    def __post_init__(self):
        if not callable(self.inertia):
            raise DesignError("fallback inertia must be a callable q -> the model's inertia per input")
        b = self.fraction
        if not (isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b) and 0 < b <= 1):
            raise DesignError(f"fallback fraction must be in (0, 1], got {b!r}")
        n = self.refused_samples
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise DesignError(f"fallback refused_samples must be an integer >= 1, got {n!r}")
        for what, r, least in (("energy_ratio", self.energy_ratio, 1), ("deadline_ratio", self.deadline_ratio, 1),
                               ("harm_deadline_ratio", self.harm_deadline_ratio, 1),
                               ("rest_time", self.rest_time, 0)):
            if not (isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r) and r >= least):
                raise DesignError(f"fallback {what} must be finite and >= {least}, got {r!r}")
        if self.coupling is not None and not self.coupling.slow_fraction <= b:
            raise DesignError(f"fallback coupling slow_fraction must be at most the fraction {b:g}, got "
                              f"{self.coupling.slow_fraction!r}")

    def rates(self, q, dt) -> list:
        """c_i = beta m_i / dt, the rate gain of each input."""
        return [self.fraction * m / dt for m in self.inertia(q)]

    def gains(self, q, dt, w) -> list:
        """c_i = (beta_slow + (beta - beta_slow) w) m_i / dt, w in [0, 1] (a `Coupling`'s law)."""
        lo = self.coupling.slow_fraction
        return [(lo + (self.fraction - lo) * w) * m / dt for m in self.inertia(q)]

    def share(self, x, q):
        """w in [0, 1]: the share of the storage outside the coupling's state, clipped by construction."""
        e, r = self.storage(list(x), q), self.coupling.residual(list(x), q)
        return (_fn.clip(2 * (e - r) / _fn.fmax(e, FLOOR) - 1, 1) + 1) / 2

    @staticmethod
    def turned(c, g, y) -> list:
        """-c o y + g S y with S = [[0, -1], [1, 0]]: S is skew, so the turn g S y does no work."""
        return [-c[0] * y[0] - g * y[1], -c[1] * y[1] + g * y[0]]

    @staticmethod
    def bound(raw, tau_max):
        """D = max(|raw_1|, |raw_2|, tau_max) >= tau_max > 0: the law is tau_max (raw / D), alpha = tau_max / D."""
        # SymPy's Max kept unevaluated: the proof needs only alpha > 0, which tau_max > 0 gives
        return _fn.fmax(_fn.fmax(_fn.abs_(raw[0]), _fn.abs_(raw[1]), evaluate=False), tau_max, evaluate=False)

    def compose(self, c, g, y, tau_max) -> list:
        """tau = alpha (-c o y + g S y), alpha = tau_max / D in (0, 1]: the law of a `Coupling` from its gains c and
        turn g. Written tau_max (raw_i / D) so that |tau_i| <= tau_max holds in IEEE arithmetic too: |raw_i| <= D,
        so the rounded quotient is at most 1 in magnitude, and so is its rounded product with tau_max."""
        raw = self.turned(c, g, y)
        d = self.bound(raw, tau_max)
        return [tau_max * (v / d) for v in raw]

    def law(self, x, q, tau_max, dt, sign=None) -> list:
        """The fallback's torque; SymPy, CasADi or floats.

        Without a coupling: tau_i = -clip(c_i y_i, tau_max), written -tau_max clip(c_i y_i / tau_max, 1).
        With one: `compose` of the gains at the storage's `share` and the coupling's turn, steering by ``sign``
        (the sign of theta to trust; None: the model's)."""
        y = self.outputs(list(x), q)
        if self.coupling is None:
            return [-tau_max * _fn.clip(c * v / tau_max, 1) for c, v in zip(self.rates(q, dt), y)]
        cp = self.coupling
        s = _fn.sign(cp.coefficient(q)) if sign is None else sign
        c = self.gains(q, dt, self.share(x, q))
        return self.compose(c, cp.turn(list(x), q, s, c, cp.turn_rate), y, tau_max)

    @property
    def text(self) -> str:
        if self.coupling is None:
            return (f"tau_i = -clip({self.fraction:g} m_i y_i / dt, tau_max) with y = {self.outputs_text}, m = "
                    f"{self.inertia_text}, which cannot raise "
                    f"E = {self.storage_text}")
        cp = self.coupling
        return (f"tau = alpha (-c o y + g S y) with y = {self.outputs_text}, S = [[0, -1], [1, 0]], c_i = "
                f"({cp.slow_fraction:g} + {self.fraction - cp.slow_fraction:g} w) m_i / dt, m = {self.inertia_text}, "
                f"w in [0, 1] the share of E outside x{cp.state + 1}, g a turn that drains x{cp.state + 1} "
                f"(x{cp.state + 1}' = {cp.coefficient_text} {cp.regressor_text}) and alpha in (0, 1] the bound's "
                f"scaling, which cannot raise E = {self.storage_text}")


def _rigid_body_turn(x, q, s, c, rate):
    """g of `Fallback.compose` for the rigid body: the angle psi of (x1, x2) turns as psi' = (rate / 2) s*
    (x1^2 - x2^2) / r^2, s* = -s sign(x3) the sign of x1 x2 that drains x3 (x3' = J12 x1 x2, J12 of sign s),
    which brings (x1, x2) to the nearer diagonal x1 x2 = s* r^2 / 2 and holds it there; the model's gyroscopic
    turn of psi and the damping's are cancelled. psi' = (x1 x2' - x2 x1') / r^2, in which the turn enters as
    g (x1^2 / j2 + x2^2 / j1)."""
    x1, x2, x3 = x
    j1, j2, j3 = q["j1"], q["j2"], q["j3"]
    want = rate / 2 * (-s * _fn.sign(x3)) * (x1 * x1 - x2 * x2)
    gyro = x3 * ((j3 - j1) * x1 * x1 / j2 - (j2 - j3) * x2 * x2 / j1)
    damp = x1 * x2 * (c[0] / j1 - c[1] / j2)
    return (want - gyro - damp) / _fn.fmax(x1 * x1 / j2 + x2 * x2 / j1, FLOOR)


#: The rigid body's coupling: x3' = J12 x1 x2 with J12 = (j1 - j2)/j3, whatever the torques.
RIGID_BODY_COUPLING = Coupling(state=2, regressor=lambda x: x[0] * x[1],
                               coefficient=lambda q: (q["j1"] - q["j2"]) / q["j3"],
                               residual=lambda x, q: q["j3"] * x[2] ** 2 / 2, turn=_rigid_body_turn,
                               regressor_text="x1 x2", coefficient_text="(j1 - j2)/j3")


def rigid_body_fallback(**kw) -> Fallback:
    """The rigid body's: E its kinetic energy, y the actuated rates (x1, x2), and its coupling
    (`RIGID_BODY_COUPLING`; ``coupling=None``: the plain damping and rules 1 to 5)."""
    kw = {"coupling": RIGID_BODY_COUPLING, **kw}
    return Fallback(storage=lambda x, q: (q["j1"] * x[0] ** 2 + q["j2"] * x[1] ** 2 + q["j3"] * x[2] ** 2) / 2,
                    outputs=lambda x, q: (x[0], x[1]), inertia=lambda q: (q["j1"], q["j2"]),
                    storage_text="(j1 x1^2 + j2 x2^2 + j3 x3^2)/2", outputs_text="(x1, x2)", inertia_text="(j1, j2)",
                    **kw)

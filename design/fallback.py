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

The thresholds trade a spin-up stopped against a run that would have settled handed
over; `harness.nmpc_soak` measures both (docs/nmpc.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from . import functions as _fn
from .errors import DesignError

__all__ = ["Fallback", "rigid_body_fallback"]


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

    def rates(self, q, dt) -> list:
        """c_i = beta m_i / dt, the rate gain of each input."""
        return [self.fraction * m / dt for m in self.inertia(q)]

    def law(self, x, q, tau_max, dt) -> list:
        """tau_i = -clip(c_i y_i, tau_max), written -tau_max clip(c_i y_i / tau_max, 1); SymPy, CasADi or floats."""
        return [-tau_max * _fn.clip(c * y / tau_max, 1) for c, y in zip(self.rates(q, dt), self.outputs(list(x), q))]

    @property
    def text(self) -> str:
        return (f"tau_i = -clip({self.fraction:g} m_i y_i / dt, tau_max) with y = {self.outputs_text}, m = "
                f"{self.inertia_text}, which cannot raise "
                f"E = {self.storage_text}")


def rigid_body_fallback(**kw) -> Fallback:
    """The rigid body's: E its kinetic energy, y the actuated rates (x1, x2)."""
    return Fallback(storage=lambda x, q: (q["j1"] * x[0] ** 2 + q["j2"] * x[1] ** 2 + q["j3"] * x[2] ** 2) / 2,
                    outputs=lambda x, q: (x[0], x[1]), inertia=lambda q: (q["j1"], q["j2"]),
                    storage_text="(j1 x1^2 + j2 x2^2 + j3 x3^2)/2", outputs_text="(x1, x2)", inertia_text="(j1, j2)",
                    **kw)

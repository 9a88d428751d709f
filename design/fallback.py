"""A verified fallback for an NMPC design, and the monitor in its step that switches to it.

Today's "OK" from a real-time iteration only says that the torque is finite and
within its bound; a plan built on a wrong model (a body whose j1 - j2 has the
other sign, a state the linearisation cannot move) can steer the body faster
while every step says OK. The anchor is VeriPhy/ModelPlex: a monitor in the
executable checks the controller against what was verified and, when a check
fails, hands the actuators to a law whose safety is proved.

The law: per-axis saturated damping of the plant's passive outputs y,

    tau_i = -tau_max clip(k y_i, 1),

for a storage function E of the plant with E' = sum_i tau_i y_i along the
dynamics, whatever the other terms (for the rigid body E = (j1 x1^2 + j2 x2^2 +
j3 x3^2) / 2, y = (x1, x2): the gyroscopic terms do no work). Then E' = -tau_max
sum_i y_i clip(k y_i, 1) <= 0: the energy cannot increase while the fallback acts,
on every body (the identity holds for every inertia). Claim ``no-spin-up``
(`design.nmpc_claims`) proves both steps exactly and checks the switching over a
soak.

The monitor (the same CasADi Function in the C and in `design.rti.NmpcReference`):
the fallback takes over, and stays until the controller is initialised again, on
the first sample where

1. every QP was refused on ``refused_samples`` samples running (the plan is stale);
2. the plan's remaining time Tr is outside [0, t_cap] or not finite;
3. the storage E(x) of the measured state exceeds ``energy_ratio`` times the cold plan's
   energy envelope, the largest E over the states it predicts (a minimum-time plan may
   raise E on the way, and predicts how far: on nmpc-detumble's model body the peak of
   the run is within 1.1 times the cold plan's on 40 starts of the flight world, and
   above 1.25 times only on runs that do not settle);
4. the plan misses its own deadline: its remaining time Tr exceeds both ``rest_time``
   and what is left of ``deadline_ratio`` times the cold plan's Tr since the cold start
   (a plan the body follows keeps t + Tr near its cold value; on a body whose j1 - j2
   has the other sign from the model's, t + Tr grows without end).

The thresholds trade a spin-up stopped against a run that would have settled handed
over; `harness.nmpc_soak` measures both (docs/nmpc.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from . import functions as _fn
from .errors import DesignError

__all__ = ["Fallback", "rigid_body_fallback"]


@dataclass(frozen=True)
class Fallback:
    """Saturated damping of a plant's passive outputs, with the monitor's thresholds.

    storage : ``(x, q) -> E``, q the plant's parameter values by name (a dict): the energy.
    outputs : ``(x, q) -> y``, one per input: along the plant, E' = sum_i tau_i y_i.
    gain : k of tau_i = -tau_max clip(k y_i, 1), per unit of y.
    refused_samples : samples running with every QP refused before the fallback takes over.
    energy_ratio : E(x) above this times the cold plan's energy envelope hands over to the fallback.
    deadline_ratio : Tr above this times the cold plan's Tr, less the time since, hands over (when Tr >
        rest_time).
    rest_time : a plan needing at most this long, s, is at rest for the deadline rule.
    storage_text, outputs_text : the two in words, for the header and the claim.
    """

    storage: Callable
    outputs: Callable
    storage_text: str
    outputs_text: str
    gain: float = 20.0
    refused_samples: int = 5
    energy_ratio: float = 1.25
    deadline_ratio: float = 3.0
    rest_time: float = 10.0

    def __post_init__(self):
        if not (isinstance(self.gain, (int, float)) and math.isfinite(self.gain) and self.gain > 0):
            raise DesignError(f"fallback gain must be finite and > 0, got {self.gain!r}")
        n = self.refused_samples
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise DesignError(f"fallback refused_samples must be an integer >= 1, got {n!r}")
        for what, r, least in (("energy_ratio", self.energy_ratio, 1), ("deadline_ratio", self.deadline_ratio, 1),
                               ("rest_time", self.rest_time, 0)):
            if not (isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r) and r >= least):
                raise DesignError(f"fallback {what} must be finite and >= {least}, got {r!r}")

    def law(self, x, q, tau_max) -> list:
        """tau_i = -tau_max clip(k y_i, 1), on SymPy, CasADi or floats."""
        return [-tau_max * _fn.clip(self.gain * y, 1) for y in self.outputs(list(x), q)]

    @property
    def text(self) -> str:
        return (f"tau_i = -tau_max clip({self.gain:g} y_i, 1) with y = {self.outputs_text}, which cannot raise "
                f"E = {self.storage_text}")


def rigid_body_fallback(**kw) -> Fallback:
    """The rigid body's: E its kinetic energy, y the actuated rates (x1, x2)."""
    return Fallback(storage=lambda x, q: (q["j1"] * x[0] ** 2 + q["j2"] * x[1] ** 2 + q["j3"] * x[2] ** 2) / 2,
                    outputs=lambda x, q: (x[0], x[1]), storage_text="(j1 x1^2 + j2 x2^2 + j3 x3^2)/2",
                    outputs_text="(x1, x2)", **kw)

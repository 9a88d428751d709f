"""The built-in compositions: `ekf-rigid-body` feeding `nmpc-detumble`, `nmpc-detumble-m4f` and `fast-steering`.

The estimator's quantities for the rigid body are the couplings J23, J31, J12 and the input gains
b1 = 1/j1, b2 = 1/j2; the controllers take the principal moments j1, j2, j3. `inertia` is the map
between them: the couplings fix the ratios (with j1 = 1, J23 = j2 - j3 and J31 = (j3 - 1)/j2 give
j2 = (1 + J23)/(1 - J31) and j3 = 1 + J31 j2; the third coupling follows from the identity the
estimator keeps), and the scale is the least-squares fit of (1, j2) to (1/b1, 1/b2). On estimates
of a real body it returns that body exactly; the estimator's projection keeps |J31| < 1, so the
division is defined.
"""

from __future__ import annotations

from ..composition import Composition
from ..functions import clip
from ..rigid_body import rigid_body_time_scale
from . import ekf_rigid_body, fast_steering, nmpc_detumble

__all__ = ["COMPOSITIONS", "inertia", "time_guess", "REPLAN_CHANGE"]

#: nmpc-detumble re-plans when J12 moves by this much of its value at the last cold start. Its monitor judges
#: the plan against the first one's time and energy; a plan made for the nominal J12 = 0.167 on a body whose J12
#: is 0.035 runs late against it, and the monitor hands over to the damping fallback, which cannot touch x3
#: (measured: x3 held at 0.10 rad/s to the end of a 60 s flight-world run).
REPLAN_CHANGE = 0.25


def inertia(e) -> tuple:
    """(j1, j2, j3) of the estimates ``e`` (name -> value: J23, J31, b1, b2), plain arithmetic."""
    j2 = (1 + e["J23"]) / (1 - e["J31"])
    j3 = 1 + e["J31"] * j2
    s = (1 / e["b1"] + j2 / e["b2"]) / (1 + j2 * j2)
    return (s, s * j2, s * j3)


def time_guess(e, x, g, t_cap: float = 100.0):
    """nmpc-detumble's cap on its cold guess of the time needed (its gain t_guess), from the estimated body and x:
    `design.rigid_body.rigid_body_time_scale` on the body `inertia` gives, at most t_cap (the NMPC's rule
    t_guess <= t_cap). The NMPC's own guess is that time scale on the parameters the map gives it, so with this
    cap its cold plan takes the time scale of the estimated body, not the constant 20 s its gain has alone (on a
    slow body, a plan made too short runs late and its monitor hands over). On the model from (0.5, 0.5, 0.5) it
    is 21.8 s (the minimum time: 20.0 s)."""
    j1, j2, j3 = inertia(e)
    return {"t_guess": clip(rigid_body_time_scale(x, {"j1": j1, "j2": j2, "j3": j3}, g["tau_max"]), t_cap)}


def _ekf_nmpc(plant=None):
    return Composition("ekf-nmpc-detumble", "ekf-rigid-body feeding nmpc-detumble: the estimated rates and inertia "
                       "at every 0.2 s sample; J12 changing sign or by a quarter re-plans from cold",
                       ekf_rigid_body.make(plant), nmpc_detumble.make(plant), inertia, replan_on=("J12",),
                       replan_change=REPLAN_CHANGE, tuned=time_guess)


def _ekf_nmpc_m4f(plant=None):
    return Composition("ekf-nmpc-detumble-m4f", "ekf-rigid-body feeding nmpc-detumble-m4f: the Cortex-M4F "
                       "configuration (N = 12, whitened QP), validated in double and float; the estimated rates and "
                       "inertia at every 0.2 s sample, J12 changing sign or by a quarter re-plans from cold",
                       ekf_rigid_body.make(plant), nmpc_detumble.make_m4f(plant), inertia, replan_on=("J12",),
                       replan_change=REPLAN_CHANGE, tuned=time_guess)


def _ekf_fast(plant=None):
    return Composition("ekf-fast-steering", "ekf-rigid-body feeding fast-steering at the gyro rate: certainty "
                       "equivalence, for a small processor", ekf_rigid_body.make(plant), fast_steering.make(plant),
                       inertia)


#: name -> factory ``make(plant=None)``
COMPOSITIONS = {"ekf-nmpc-detumble": _ekf_nmpc, "ekf-nmpc-detumble-m4f": _ekf_nmpc_m4f,
                "ekf-fast-steering": _ekf_fast}

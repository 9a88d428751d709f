"""`ekf-rigid-body`: an extended Kalman filter of the rigid body's rates, couplings and input gains.

rbsteer's own, not in the paper. From the gyros (x, every sample) and the torques applied over
the last sample, it estimates x = (x1, x2, x3), the couplings J23, J31, J12 and the input gains
b1 = 1/j1, b2 = 1/j2: what gyros and torques on axes 1 and 2 identify (claim ``observability``;
docs/estimator.md says what they do not). The estimates stay in the physical set: |J| < 1, the
triangle rules in coupling form J23 + J31 + J12 + J23 J31 J12 = 0, and each b at least 1% of its
nominal value, by `coupling_projection`.
"""

from __future__ import annotations

import math

from ..estimator import Ekf, Estimated, Projection
from ..functions import abs_, atanh, clip, fmax, tanh
from ..rigid_body import COUPLING_NAMES, rigid_body
from ..spec import Gain

__all__ = ["make", "GAINS", "COUPLINGS", "GAINS_OF_INPUTS", "coupling_projection", "COUPLING_LIMIT", "GAIN_FLOOR",
           "PSEUDO_VARIANCE"]

#: |J| is clipped to this before the equality is solved (atanh is finite below 1).
COUPLING_LIMIT = 1.0 - 1e-6
#: The variance of the identity's pseudo-measurement. Measured on the claim's trial (24 runs, 3 s): at 1e-8 the
#: filter is overconfident (mean NEES 126 against 7: measured again at every sample, at an estimate that moves,
#: the identity's normal turns and its information leaks into the tangent directions); at 1e-4 (and without the
#: pseudo-measurement at all, mean 8.6) it is consistent; the projection keeps the identity exactly either way.
PSEUDO_VARIANCE = 1e-4
#: The smallest input gain the projection keeps, relative to its nominal value.
GAIN_FLOOR = 0.01


def _coupling(name):
    return Estimated(name, lambda p, n=name: p[n], name, "1", q="q_J", p0="p0_J",
                     doc=f"the coupling {name} of Euler's equations")


def _b1(p):
    return 1 / p["j1"]


def _b2(p):
    return 1 / p["j2"]


COUPLINGS = tuple(_coupling(n) for n in COUPLING_NAMES)
GAINS_OF_INPUTS = (
    Estimated("b1", _b1, "1/j1", "1/(kg m^2)", q="q_b", p0="p0_b", input="tau1", scaled=True,
              doc="the gain of tau1 on x1', 1/j1"),
    Estimated("b2", _b2, "1/j2", "1/(kg m^2)", q="q_b", p0="p0_b", input="tau2", scaled=True,
              doc="the gain of tau2 on x2', 1/j2"),
)


def _identity(e):
    J23, J31, J12 = (e[n] for n in COUPLING_NAMES)
    return (J23 + J31 + J12 + J23 * J31 * J12,)


def _project(e):
    """In a_i = atanh(J_i) (each J first clipped to COUPLING_LIMIT), the identity is a1 + a2 + a3 = 0 (it is the
    numerator of tanh(a1 + a2 + a3)) and |J_i| <= COUPLING_LIMIT is |a_i| <= A = atanh(COUPLING_LIMIT): a minus its
    mean, shrunk by A / max(A, max |a_i|) when it leaves the box, lies in both, and a point of the set is left as
    it is. Then J_i = tanh(a_i)."""
    a = [atanh(clip(e[n], COUPLING_LIMIT)) for n in COUPLING_NAMES]
    mean = (a[0] + a[1] + a[2]) / 3
    c = [v - mean for v in a]
    A = math.atanh(COUPLING_LIMIT)
    k = A / fmax(A, fmax(abs_(c[0]), fmax(abs_(c[1]), abs_(c[2]))))
    out = dict(e)
    out.update({n: tanh(k * v) for n, v in zip(COUPLING_NAMES, c)})
    for n in ("b1", "b2"):
        if n in e:
            out[n] = fmax(e[n], GAIN_FLOOR)
    return out


def coupling_projection() -> Projection:
    return Projection("|J23|, |J31|, |J12| < 1 and J23 + J31 + J12 + J23 J31 J12 = 0 (the triangle rules in "
                      f"coupling form); b1, b2 >= {GAIN_FLOOR:g} of their nominal values",
                      _identity, _project, variance=PSEUDO_VARIANCE)


GAINS = (
    Gain("r", 1e-6, doc="variance of each gyro's noise per sample", unit="(rad/s)^2"),
    Gain("q_x", 1e-10, doc="process noise of the rates, per second", unit="(rad/s)^2/s"),
    Gain("q_J", 1e-9, doc="random walk of each coupling, per second", unit="1/s"),
    Gain("q_b", 1e-9, doc="random walk of each gain relative to its nominal value, per second", unit="1/s"),
    Gain("p0_J", 2.5e-3, doc="initial variance of each coupling", unit="1"),
    Gain("p0_b", 1e-2, doc="initial variance of each gain relative to its nominal value", unit="1"),
)

_NOTES = ("Discrete EKF on the RK4 of the plant over dt (a run-time input); one scalar update per gyro and one "
          "pseudo-measurement of the coupling identity, each in Joseph form; estimates projected after each update.")


def make(plant=None) -> Ekf:
    return Ekf(name="ekf-rigid-body",
               description="EKF of the rates, the couplings J23, J31, J12 and the input gains 1/j1, 1/j2 from gyros "
                           "and torques",
               estimated=COUPLINGS + GAINS_OF_INPUTS, gains=GAINS, projection=coupling_projection(),
               plant=plant if plant is not None else rigid_body(), notes=_NOTES)

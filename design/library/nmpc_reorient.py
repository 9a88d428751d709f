"""`nmpc-reorient`: rest-to-rest reorientation with two torques, minimum-time NMPC by real-time iteration.

rbsteer's own, not in the paper. The spacecraft with a failed wheel has to re-point, not
only to stop spinning, and no continuous time-invariant feedback can steer it to rest at
an attitude with two torques (Byrnes and Isidori 1991). A re-planning controller can:
the minimum-time problem of `design.nmpc` on the attitude plant (`design.attitude`:
modified Rodrigues parameters from the target and the rates, torques on principal axes 1
and 2), one Gauss-Newton QP a sample (`design.rti`, CasADi's qrqp). The benchmark is
Betts' asymmetric body, diag(5621, 4547, 2364) kg m^2, |tau_i| <= 50 N m, at rest 150
degrees from the target about the first axis; the slew is done when the attitude error is
below 0.1 degree and the rates below 1e-3 rad/s, held (`design.attitude.ATTITUDE_SETTLE`).
Its figures against `rbsteer mintime --plant rigid-body-attitude` are in docs/nmpc.md.
"""

from __future__ import annotations

from ..attitude import ATTITUDE_SETTLE, BETTS_INERTIA, attitude_fallback, attitude_time_scale, rigid_body_attitude
from ..nmpc import Nmpc
from ..spec import Gain

__all__ = ["make", "GAINS"]

GAINS = (
    Gain("tau_max", 50.0, doc="torque bound, a hard constraint of every QP and a clip of the output (the plant's "
                              "Input.bound when it declares one)", unit="N m"),
    Gain("rho", 1e8, doc="weight of the terminal error |x_N|^2/2 against the time: the end error of a plan is of "
                         "the order of 1 / (rho |x'|), below the 0.1-degree pointing at 1e8", unit="s"),
    Gain("mu", 1e-4, doc="damping added to the QP's Hessian (Levenberg-Marquardt)", unit="1"),
    Gain("eps", 1e-6, doc="weight of the input regularisation |tau/tau_max|^2/2", unit="s"),
    Gain("t_guess", 60.0, doc="the most the cold start's guess of the time the slew needs may be (the guess: "
                              "design.attitude.attitude_time_scale of x, the body and the bound)", unit="s"),
)


def make(plant=None) -> Nmpc:
    return Nmpc(
        name="nmpc-reorient",
        description="Minimum-time NMPC by real-time iteration (qrqp), re-pointing to rest at the target with two "
                    "torques |tau| <= tau_max",
        horizon=20, gains=GAINS, cold_iterations=30, iterations=1, qp_max_iter=100, sample=0.2, t_final=60.0,
        plant=plant if plant is not None else rigid_body_attitude(BETTS_INERTIA),
        fallback=attitude_fallback(), time_scale=attitude_time_scale, settle=ATTITUDE_SETTLE,
        notes="Minimum-time objective with a terminal least-squares term and a free remaining time on the "
              "attitude plant (MRP and rates); no terminal equality constraint.")

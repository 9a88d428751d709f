"""`nmpc-detumble`: minimum-time NMPC by real-time iteration, generated to C with the same contract.

rbsteer's own, not in the paper. The controller re-plans the minimum-time steering of
`rbsteer mintime` at every sample (design.nmpc) with one Gauss-Newton QP (design.rti,
CasADi's qrqp), warm-started from the previous plan shifted by one sample. Two
configurations: ``nmpc-detumble`` (N = 20 intervals, for a host or an application
processor; double only: its QP in the plan's units has cond(H) near 1e8, so float leaves
it no correct digit, harness/nmpc.py) and ``nmpc-detumble-m4f`` (N = 12, sized for a
Cortex-M4F: code, state and stack within 256 KB of flash and 64 KB of RAM; figures in
docs/performance.md), validated in double and float: its QP is whitened
(`design.nmpc.QP_FORMS`), cond(H) <= 9001 by construction, so the M4F's single-precision
FPU can run it, and solved by DAQP (`design.qp_daqp`), whose answers called solved lie
inside their box where qrqp's do not always (issue 19; docs/nmpc.md).
"""

from __future__ import annotations

from ..fallback import rigid_body_fallback
from ..nmpc import Nmpc
from ..rigid_body import rigid_body, rigid_body_time_scale
from ..spec import Gain

__all__ = ["make", "make_m4f", "GAINS", "GAINS_WHITENED"]

GAINS = (
    Gain("tau_max", 50.0, doc="torque bound, a hard constraint of every QP and a clip of the output", unit="N m"),
    Gain("rho", 1e6, doc="weight of the terminal error |x_N|^2/2 against the time", unit="s^3/rad^2"),
    Gain("mu", 1e-4, doc="damping added to the QP's Hessian (Levenberg-Marquardt)", unit="1"),
    Gain("eps", 1e-6, doc="weight of the input regularisation |tau/tau_max|^2/2", unit="s"),
    Gain("t_guess", 20.0, doc="the most the cold start's guess of the time the steering needs may be (the guess: "
                              "design.rigid_body.rigid_body_time_scale of x, the body and the bound)", unit="s"),
)

#: nmpc-detumble-m4f's gains: its QP is whitened (design.nmpc.QP_FORMS), so rho weighs the terminal error in the
#: metric of its own sensitivity and mu damps the scaled step: cond(H) <= 1 + (rho + eps) / mu = 9001. Chosen
#: with the metric's floor 1e-3 (the design's terminal_floor) over 1e3/0.2, 5e3/1 and floors 1e-6 to 1e-3 as the
#: one that settles from the four starts of closed-loop-time, and the same moved by 1e-9, at 50, 100, 200 and
#: 500 N m (32 of 32; 1e3/0.2 with 1e-6: 20 of 32, none at 500 N m; docs/nmpc.md).
GAINS_WHITENED = tuple(
    Gain("rho", 9e3, doc="weight of the terminal error |L^-1 x_N|^2/2 against the time, L L' = A A' + floor I the "
                         "metric of its sensitivity A (the whitened QP)", unit="s") if g.name == "rho"
    else Gain("mu", 1.0, doc="damping added to the QP's Hessian in the scaled step (Levenberg-Marquardt)", unit="s")
    if g.name == "mu" else g for g in GAINS)

_NOTES = ("Minimum-time objective with a terminal least-squares term and a free remaining time: no "
          "terminal equality constraint, so the QP stays regular near the origin.")
_NOTES_M4F = _NOTES + (" The QP is whitened: scaled steps, the terminal error in the metric of its own sensitivity, "
                       "cond(H) <= 1 + (rho + eps) / mu = 9001, the conditioning a single-precision solve needs. "
                       "Its QP solver is DAQP, whose answers called solved lie in their box, in float too.")


def make(plant=None) -> Nmpc:
    return Nmpc(
        name="nmpc-detumble",
        description="Minimum-time NMPC by real-time iteration (qrqp), steering x to rest under |tau| <= tau_max",
        horizon=20, gains=GAINS, cold_iterations=30, iterations=1, qp_max_iter=100,
        plant=plant if plant is not None else rigid_body(), fallback=rigid_body_fallback(),
        time_scale=rigid_body_time_scale, notes=_NOTES)


#: nmpc-detumble-m4f's cold start is made again from a guess this many times as long when its QPs end in a cycle
#: (`design.nmpc.Nmpc.cold_retry`): from a guess below the minimum time its exact QPs (DAQP) can alternate between two
#: short plans that both miss rest.
M4F_COLD_RETRY = 1.5


def make_m4f(plant=None) -> Nmpc:
    return Nmpc(
        name="nmpc-detumble-m4f",
        description="nmpc-detumble sized for a Cortex-M4F: N = 12 intervals",
        horizon=12, gains=GAINS_WHITENED, cold_iterations=30, cold_retry=M4F_COLD_RETRY, iterations=1,
        qp_max_iter=100, qp_solver="daqp",
        qp_tol=1e-4, qp_form="whitened", terminal_floor=1e-3, precisions=("double", "float"),
        plant=plant if plant is not None else rigid_body(), target="cortex-m4f",
        fallback=rigid_body_fallback(), time_scale=rigid_body_time_scale, notes=_NOTES_M4F)

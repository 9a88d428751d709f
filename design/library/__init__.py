"""The built-in designs, by name."""

from . import (
    adaptive_steering,
    ekf_rigid_body,
    fast_steering,
    nmpc_detumble,
    nmpc_reorient,
    paper_adaptive,
    paper_adaptive_robust,
    paper_known,
    smooth_steering,
)

#: The compositions (`design.composition.Composition`, an estimator feeding a controller), name -> factory:
#: `rbsteer simulate` and `rbsteer sweep --design NAME` fly them; they are not in `ALL` (verify, generate and
#: harness serve their parts, which are).
from .compositions import COMPOSITIONS

__all__ = ["ALL", "BUILTIN", "COMPOSITIONS", "ESTIMATORS", "NMPC", "PLANTS", "ROBUSTNESS_DEFAULT", "builtin"]

#: The closed-form laws (`design.spec.Design`), name -> factory ``make(plant=None)``
BUILTIN = {
    "paper-known": paper_known.make,
    "paper-adaptive": paper_adaptive.make,
    "smooth-steering": smooth_steering.make,
    "fast-steering": fast_steering.make,
    "paper-adaptive-robust": paper_adaptive_robust.make,
    "adaptive-steering": adaptive_steering.make,
}


#: The NMPC designs (`design.nmpc.Nmpc`): an optimisation per sample instead of a closed-form law.
NMPC = {
    "nmpc-detumble": nmpc_detumble.make,
    "nmpc-detumble-m4f": nmpc_detumble.make_m4f,
    "nmpc-reorient": nmpc_reorient.make,
}
#: The estimators (`design.estimator.Ekf`): the plant's state and parameters from its measurements.
ESTIMATORS = {
    "ekf-rigid-body": ekf_rigid_body.make,
}
#: Every built-in design: the closed-form laws (`BUILTIN`), the NMPC designs, then the estimators.
ALL = {**BUILTIN, **NMPC, **ESTIMATORS}
#: The designs `rbsteer robustness` compares when none is named: the fastest of each kind, and the smooth law.
ROBUSTNESS_DEFAULT = ("nmpc-detumble", "fast-steering", "smooth-steering")


def _attitude(axes):
    from ..attitude import BETTS_INERTIA, rigid_body_attitude

    return lambda inertia=None: rigid_body_attitude(BETTS_INERTIA if inertia is None else inertia, axes)


def _rate(inertia=None):
    from ..rigid_body import rigid_body

    return rigid_body(inertia)


#: The built-in plants by name (`rbsteer mintime --plant`), each a factory of the principal inertia (None: its
#: default body): the two-torque rigid body's rates, and its attitude with two torques or three (Betts' body).
PLANTS = {
    "rigid-body": _rate,
    "rigid-body-attitude": _attitude((1, 2)),
    "rigid-body-attitude-3": _attitude((1, 2, 3)),
}


def builtin(name: str, plant=None):
    """Build the built-in design ``name`` (see `ALL`)."""
    return ALL[name](plant)

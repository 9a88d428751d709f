"""The rigid-body plant of eqs. (2)-(3): angular velocity in principal axes, torques on axes 1 and 2.

Written once as plain arithmetic, so the same functions build SymPy expressions,
CasADi SX and floats::

    x1' = J23 x2 x3 + u1,   x2' = J31 x3 x1 + u2,   x3' = J12 x1 x2,

with J23 = (j2 - j3)/j1, J31 = (j3 - j1)/j2, J12 = (j1 - j2)/j3 and the
normalised inputs u_i = tau_i / j_i (so tau1 = j1 u1, tau2 = j2 u2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from .errors import InertiaError

__all__ = [
    "COUPLING_NAMES",
    "DEFAULT_INERTIA",
    "INERTIA_NAMES",
    "RigidBody",
    "coupling",
    "drift",
    "dynamics",
    "input_fields",
    "torques",
    "validate_inertia",
]

#: Default principal inertia, kg m^2: the spacecraft hub of Basilisk's attitude examples.
DEFAULT_INERTIA = (900.0, 800.0, 600.0)
INERTIA_NAMES = ("j1", "j2", "j3")
COUPLING_NAMES = ("J23", "J31", "J12")


def validate_inertia(j1, j2, j3) -> tuple[float, float, float]:
    """Check that (j1, j2, j3) are the principal moments of a real rigid body.

    Raises
    ------
    InertiaError
        Naming the violated condition: a non-finite or non-positive moment, or a
        triangle inequality (j1 + j2 >= j3 and its two cyclic companions).
    """
    js = (j1, j2, j3)
    for name, j in zip(INERTIA_NAMES, js):
        if isinstance(j, bool) or not isinstance(j, Real):
            raise InertiaError(f"inertia {name} = {j!r} is not a real number")
        if not math.isfinite(j):
            raise InertiaError(f"inertia {name} = {j!r} is not finite")
        if j <= 0:
            raise InertiaError(f"inertia {name} = {j!r} kg m^2 must be > 0")
    for (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        if js[a] + js[b] < js[c]:
            raise InertiaError(
                f"inertia violates the triangle inequality {INERTIA_NAMES[a]} + "
                f"{INERTIA_NAMES[b]} >= {INERTIA_NAMES[c]} ({js[a]!r} + {js[b]!r} < {js[c]!r}): "
                "no rigid body has these principal moments"
            )
    return js


def coupling(j1, j2, j3):
    """The Euler-equation coefficients (J23, J31, J12) of eq. (3)."""
    return ((j2 - j3) / j1, (j3 - j1) / j2, (j1 - j2) / j3)


def drift(x, J):
    """f(x) of eq. (2): the torque-free Euler equations, J = (J23, J31, J12)."""
    x1, x2, x3 = x
    J23, J31, J12 = J
    return (J23 * x2 * x3, J31 * x3 * x1, J12 * x1 * x2)


def input_fields():
    """g1 = e1 and g2 = e2 of eq. (2) (torques along principal axes 1 and 2)."""
    return ((1, 0, 0), (0, 1, 0))


def dynamics(x, u, J):
    """x' = f(x) + g1 u1 + g2 u2."""
    f = drift(x, J)
    g1, g2 = input_fields()
    return tuple(f[i] + g1[i] * u[0] + g2[i] * u[1] for i in range(3))


def torques(u, inertia):
    """Physical torques (tau1, tau2) in N m from normalised inputs: tau_i = j_i u_i."""
    return (inertia[0] * u[0], inertia[1] * u[1])


@dataclass(frozen=True)
class RigidBody:
    """A rigid body with torques on principal axes 1 and 2.

    ``inertia=None`` leaves the body free: proofs then treat J23, J31, J12 as
    independent symbols, so a verdict holds for every body. A numeric inertia
    (kg m^2) is validated here and fixes the J's.

    Examples
    --------
    >>> RigidBody((900, 800, 600)).numeric_inertia
    (900, 800, 600)
    """

    inertia: tuple | None = None

    def __post_init__(self):
        if self.inertia is not None:
            if len(self.inertia) != 3:
                raise InertiaError(f"inertia needs 3 principal moments, got {len(self.inertia)}")
            object.__setattr__(self, "inertia", tuple(validate_inertia(*self.inertia)))

    @property
    def is_symbolic(self) -> bool:
        return self.inertia is None

    @property
    def numeric_inertia(self) -> tuple:
        """The inertia used for numerical work: the body's own, else DEFAULT_INERTIA."""
        return self.inertia if self.inertia is not None else DEFAULT_INERTIA

"""rbsteer's symbolic core: the rigid-body model, designs, and the checks of their claims."""

from .errors import DesignError, InertiaError, RbsteerError
from .plant import DEFAULT_INERTIA, RigidBody
from .spec import Design, Gain, Params

__all__ = [
    "DEFAULT_INERTIA",
    "Design",
    "DesignError",
    "Gain",
    "InertiaError",
    "Params",
    "RbsteerError",
    "RigidBody",
]

"""rbsteer's symbolic core: plants, designs, and the checks of their claims."""

from .errors import DesignError, InertiaError, ParameterError, PlantError, RbsteerError
from .plant import Derived, Input, Parameter, Plant, Signal
from .rigid_body import DEFAULT_INERTIA, RigidBody, rigid_body
from .rules import Rule, positive
from .spec import Design, Gain, Params

__all__ = [
    "DEFAULT_INERTIA",
    "Derived",
    "Design",
    "DesignError",
    "Gain",
    "InertiaError",
    "Input",
    "Parameter",
    "ParameterError",
    "Params",
    "Plant",
    "PlantError",
    "RbsteerError",
    "RigidBody",
    "Rule",
    "Signal",
    "positive",
    "rigid_body",
]

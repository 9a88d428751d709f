"""Errors raised for bad designs and bad input: each names the problem it found."""

__all__ = ["DesignError", "InertiaError", "ParameterError", "PlantError", "RbsteerError"]


class RbsteerError(Exception):
    """Base class of the errors rbsteer reports to a user as one line (exit code 2)."""


class DesignError(RbsteerError):
    """A design is malformed: wrong dimensions, unknown symbols, missing parts."""


class PlantError(DesignError):
    """A plant is malformed: names, dimensions, rules or fields that do not fit together."""


class ParameterError(DesignError):
    """Parameter values that break the plant's validity rules (not finite, not > 0, ...)."""


#: The rigid body's name for a `ParameterError`: an inertia no rigid body can have.
InertiaError = ParameterError

"""Errors raised for bad designs and bad input: each names the problem it found."""

__all__ = ["DesignError", "InertiaError", "RbsteerError"]


class RbsteerError(Exception):
    """Base class of the errors rbsteer reports to a user as one line (exit code 2)."""


class DesignError(RbsteerError):
    """A design is malformed: wrong dimensions, unknown symbols, missing parts."""


class InertiaError(DesignError):
    """An inertia that no rigid body can have (non-positive, or a triangle inequality violated)."""

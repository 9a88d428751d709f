"""The run-time parameter vector a controller's C takes: the plant's parameters, then the gains, with their rules.

One mixin for every kind of design that has a ``plant`` and ``gains`` (`design.spec.Design`,
`design.nmpc.Nmpc`), so that the generated C, the harness and the simulations read the
vector, its defaults, units and validity rules from one definition.
"""

from __future__ import annotations

import dataclasses
import math

from .rules import positive

__all__ = ["RunTimeVector"]


class RunTimeVector:
    """Properties of the run-time vector of a design with ``plant`` and ``gains`` (tuple of `Gain`)."""

    @property
    def gain_names(self) -> tuple:
        return tuple(g.name for g in self.gains)

    @property
    def default_gains(self) -> dict:
        return {g.name: g.default for g in self.gains}

    @property
    def vector_names(self) -> tuple:
        """The run-time parameter vector of the generated C: the plant's parameters, then the gains."""
        return self.plant.param_names + self.gain_names

    @property
    def vector_defaults(self) -> tuple:
        return tuple(self.plant.numeric_values) + tuple(g.default for g in self.gains)

    @property
    def vector_units(self) -> dict:
        return dict(self.plant.param_units, **{g.name: g.unit for g in self.gains})

    @property
    def gain_rules(self) -> tuple:
        """The rules a kind's gains need together, beyond each positive gain > 0 (none unless the kind says)."""
        return ()

    def sampling_rules(self, method: str = "rk4") -> tuple:
        """Rules on step's dt with the vector (`design.checks.dt_rules.DtRule`), the controller states advanced by
        ``method``: none unless the kind derives them."""
        return ()

    def dt_allowed(self, values, dt, method: str = "rk4") -> bool:
        """Whether ``dt`` obeys every rule of `sampling_rules` at the (valid) parameter vector ``values``."""
        mapping = dict(zip(self.vector_names, (float(v) for v in values)))
        return all(r.holds(mapping, dt) for r in self.sampling_rules(method))

    @property
    def rules(self) -> tuple:
        """Validity rules of the run-time parameter vector: the plant's, each positive gain > 0, and `gain_rules`."""
        return (tuple(self.plant.rules) + tuple(positive(g.name) for g in self.gains if g.positive)
                + tuple(self.gain_rules))

    def vector_valid(self, values) -> bool:
        """The C's parameter check: every value finite, every rule of `rules` holds."""
        values = [float(v) for v in values]
        if len(values) != len(self.vector_names) or not all(math.isfinite(v) for v in values):
            return False
        mapping = dict(zip(self.vector_names, values))
        return all(r.holds(mapping) for r in self.rules)

    def with_plant(self, plant):
        """The same design on another plant of the same shape (e.g. a numeric body)."""
        return dataclasses.replace(self, plant=plant)

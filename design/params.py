"""A read-only parameter mapping whose unknown keys raise a `DesignError` naming the key."""

from __future__ import annotations

from collections.abc import Mapping

from .errors import DesignError

__all__ = ["Params"]


class Params(Mapping):
    """Read-only parameter mapping whose unknown keys raise a `DesignError` naming the key."""

    def __init__(self, values: dict, what: str = "design"):
        self._values = dict(values)
        self._what = what

    def __getitem__(self, key):
        try:
            return self._values[key]
        except KeyError:
            known = ", ".join(self._values)
            raise DesignError(f"{self._what} reads unknown parameter {key!r} (known: {known})") from None

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

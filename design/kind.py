"""What every kind of controller answers for itself, and the registries that find a kind's part in a layer.

A *kind* of controller is a value type: `design.spec.Design` (a closed-form law with
a Lyapunov proof) and `design.nmpc.Nmpc` (a real-time-iteration NMPC) today. At the
design layer a kind answers through `ControllerKind`: its run-time parameter vector
(`design.vector.RunTimeVector`), its claims and how they are decided, and the
precisions it is validated in. Every layer above (``codegen``, ``harness``, the
command line) keeps its own part of each kind in a `KindRegistry` keyed by the kind's
type, so generic code asks the value, never its type, and data still flows one way:
a layer knows the kinds below it, never the layers above.

Adding a kind: its value here (one module that implements `ControllerKind`), and one
part registered in each layer that serves it (``codegen/kinds``, ``harness/kinds.py``,
``rbsteer/kinds.py``). A layer without a part for it refuses the design in one line.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from .errors import DesignError

__all__ = ["ControllerKind", "KindRegistry", "PRECISIONS"]

#: The C precisions rbsteer builds: ``rbsteer_real`` is double or float.
PRECISIONS = ("double", "float")


@runtime_checkable
class ControllerKind(Protocol):
    """A controller design of any kind, as the loader, the ledger and every layer see it.

    Besides these, a kind carries the run-time vector of `design.vector.RunTimeVector`
    (``plant``, ``gains``, ``vector_names``, ``rules``, ...), and may say ``decide_cost``: how long
    deciding its claims takes against a closed-form design's (about 1 s; 1 when it does not say), so
    that designs verified in parallel start the longest first (`design.parallel.ordered_map`).
    """

    name: str
    description: str
    #: the ids it claims, in order (in `design.ledger.CLAIMS` or its kind's own table)
    claims: tuple
    #: the C builds it is validated in (of `PRECISIONS`)
    precisions: tuple

    def decide_claims(self) -> list:
        """Each of its claims decided (a list of `design.claim.Claim`); a check that cannot decide one
        gives ``undecided`` with the reason, never an exception."""
        ...

    def precision_refusal(self, real: str) -> str | None:
        """None when its C is validated in ``real``, else why not, in one line."""
        ...

    def symbolic_content(self) -> list:
        """What its own code (laws, functions of its fields) computes, as SymPy expressions on symbols: with
        its values, what its verdicts depend on (`design.cache` keys them by it)."""
        ...


def precision_refusal(design, real: str) -> str | None:
    """The usual `ControllerKind.precision_refusal`: refused unless ``real`` is in ``design.precisions``."""
    if real in design.precisions:
        return None
    return (f"{design.name} is validated in {', '.join(design.precisions)} only, and its C refuses a {real} build "
            "(see its header)")


class KindRegistry:
    """One layer's part of each kind, found by the design's type (its class or the nearest base registered).

    >>> parts = KindRegistry("code generator")
    >>> @parts.register(int)
    ... class IntPart: ...
    >>> type(parts.part(True)).__name__     # bool is an int
    'IntPart'
    """

    def __init__(self, what: str):
        self.what = what
        self._parts: dict[type, object] = {}

    def register(self, kind: type):
        """Class decorator: an instance of the decorated class is this layer's part of ``kind``."""

        def add(cls):
            self._parts[kind] = cls()
            return cls

        return add

    def parts(self) -> list:
        """Every kind's part, in the order they were registered."""
        return list(self._parts.values())

    def find(self, design):
        """This layer's part of ``design``'s kind, or None if it has none."""
        return next((self._parts[cls] for cls in type(design).__mro__ if cls in self._parts), None)

    def part(self, design):
        """This layer's part of ``design``'s kind; `DesignError` naming the kind if it has none."""
        found = self.find(design)
        if found is not None:
            return found
        raise DesignError(f"design {getattr(design, 'name', design)!r} is a {type(design).__name__}, which has no "
                          f"{self.what} (kinds served: {', '.join(sorted(t.__name__ for t in self._parts))})")

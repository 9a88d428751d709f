"""When a plant counts as arrived: groups of its states, each under a tolerance (`Settle`), from a target.

Used by the NMPC designs (`design.nmpc.Nmpc.settle`), their claim ``closed-loop-time``, the closed
loops of `design.rti` and the benchmarks; no dependencies, so every one of them can import it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SETTLE_TOL", "Settle", "settled_mask"]

#: |x| below which the plant counts as at rest, by default (its state units), as `rbsteer simulate --tol`'s.
SETTLE_TOL = 1e-3


@dataclass(frozen=True)
class Settle:
    """One group of consecutive states and the Euclidean norm under which the group counts as at its target.

    A design's ``settle`` is a tuple of groups covering the state in order; the plant has arrived when every
    group is below its tolerance. The default is one group, the whole state, at `SETTLE_TOL`; the attitude
    plant's are its modified Rodrigues parameters (|s| < tan(0.1 deg / 4), an attitude error below 0.1 degree,
    exactly) and its rates (|x| < 1e-3 rad/s): `design.attitude.ATTITUDE_SETTLE`.
    """

    size: int
    tol: float
    text: str  # what the bound means, in the plant's words: "|x| < 1e-3"
    #: what a plot shows for the group instead of its states: (name, unit, the group's norm -> the value), e.g.
    #: the attitude error in degrees from |s|; None: the states themselves
    signal: tuple | None = None
    quantity: str = ""  # the group's states in words, for a plot's axis ("" : the plant's state quantity)


def settled_mask(groups, xs):
    """A boolean per row of ``xs`` (states): whether every group of ``groups`` is below its tolerance."""
    import numpy as np

    xs = np.atleast_2d(np.asarray(xs, float))
    ok = np.ones(len(xs), bool)
    at = 0
    for g in groups:
        ok &= np.linalg.norm(xs[:, at:at + g.size], axis=1) < g.tol
        at += g.size
    return ok

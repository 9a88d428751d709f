"""A number type that carries, beside its value, the scale of its rounding error.

Evaluating a law on `Scaled` inputs runs the same plain-arithmetic definition
as the C, and gives for each result a scale s with |fl(f) - f| <~ c eps s: the
first-order propagation of each operation's rounding (s >= |value|). Where s
greatly exceeds |f| the computation cancels and no relative bound near eps can
hold. Works elementwise on numpy arrays.

It has a method for each function of `design.functions` (``tanh``, ``sat``, ...),
which that module's dispatch calls, so a law that uses them runs on `Scaled` too:
f(v) propagates |f'(v)| s, plus its own rounding |f(v)| (a library function's
error is a few ulps of its result); ``abs_`` and ``sign`` round nothing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Scaled"]


class Scaled:
    __slots__ = ("v", "s")
    __array_priority__ = 100  # numpy scalars defer to our operators

    def __init__(self, v, s=None):
        self.v = v
        self.s = np.abs(v) if s is None else s

    @staticmethod
    def _lift(o):
        return o if isinstance(o, Scaled) else Scaled(o)

    def _new(self, v, propagated):
        return Scaled(v, propagated + np.abs(v))  # + this operation's own rounding

    def __add__(self, o):
        o = self._lift(o)
        return self._new(self.v + o.v, self.s + o.s)

    __radd__ = __add__

    def __sub__(self, o):
        o = self._lift(o)
        return self._new(self.v - o.v, self.s + o.s)

    def __rsub__(self, o):
        return self._lift(o) - self

    def __mul__(self, o):
        o = self._lift(o)
        return self._new(self.v * o.v, self.s * np.abs(o.v) + np.abs(self.v) * o.s)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = self._lift(o)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._new(self.v / o.v, self.s / np.abs(o.v) + np.abs(self.v) * o.s / o.v**2)

    def __rtruediv__(self, o):
        return self._lift(o) / self

    def __neg__(self):
        return Scaled(-self.v, self.s)

    def __pow__(self, n):
        if isinstance(n, float):  # a real power of a positive base: pow's own rounding and q w^(q-1) dw
            with np.errstate(divide="ignore", invalid="ignore"):
                v = self.v**n
                return self._new(v, abs(n) * np.abs(v / self.v) * self.s)
        if not (isinstance(n, int) and n >= 0):
            raise TypeError("Scaled supports non-negative integer and real powers only")
        out = Scaled(np.ones_like(self.v) if isinstance(self.v, np.ndarray) else 1.0, 0.0 * self.s)
        for _ in range(n):
            out = out * self
        return out

    # --- the functions of design.functions (its dispatch calls these by name) ---

    def sqrt(self):
        return self**0.5

    def tanh(self):
        t = np.tanh(self.v)
        return self._new(t, (1.0 - t * t) * self.s)

    def atan(self):
        return self._new(np.arctan(self.v), self.s / (1.0 + self.v * self.v))

    def exp(self):
        e = np.exp(self.v)
        return self._new(e, e * self.s)

    def atan2(self, x):  # self is y: d atan2 = (x dy - y dx) / (x^2 + y^2)
        x = self._lift(x)
        h = np.hypot(x.v, self.v)  # |(x, y)| without the underflow of x^2 + y^2 for tiny x and y
        safe = np.where(h > 0, h, 1.0)
        num = np.abs(x.v) / safe * self.s + np.abs(self.v) / safe * x.s  # the cosines at most 1
        # at the origin atan2 jumps: an exact input (scale 0) is exact, any other has no bound
        spread = np.where(h > 0, num / safe, np.where((self.s == 0) & (x.s == 0), 0.0, np.inf))
        return self._new(np.arctan2(self.v, x.v), spread)

    def sin(self):
        return self._new(np.sin(self.v), np.abs(np.cos(self.v)) * self.s)

    def cos(self):
        return self._new(np.cos(self.v), np.abs(np.sin(self.v)) * self.s)

    def sat(self):  # as lowered: v / sqrt(1 + v^2)
        return self / (1.0 + self * self).sqrt()

    def abs_(self):
        return Scaled(np.abs(self.v), self.s)

    def sign(self):
        return Scaled(np.sign(self.v), 0.0 * self.s)

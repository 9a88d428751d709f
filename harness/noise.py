"""The harness programs' Gaussian noise in Python: the numbers harness/noise.h draws, one stream a seed.

splitmix64 (64-bit integer steps, exactly as the C's ``unsigned long long``) gives uniforms in (0, 1),
and Box-Muller's cosine branch a standard normal from two of them, through the same libm calls as the
C (Python's math module calls the platform's libm), so a run in C and its Python reference see the
same measurements.

>>> g = gaussian_stream(7)
>>> a = [next(g) for _ in range(3)]
>>> a == [next(gaussian_stream(7)) for _ in range(1)] + a[1:]
True
"""

from __future__ import annotations

import math

__all__ = ["gaussian_stream"]

_MASK = (1 << 64) - 1


def gaussian_stream(seed: int):
    """Standard normals, one after another, from ``seed`` (an integer taken modulo 2^64)."""
    z = int(seed) & _MASK

    def uniform():
        nonlocal z
        z = (z + 0x9E3779B97F4A7C15) & _MASK
        r = z
        r = ((r ^ (r >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        r = ((r ^ (r >> 27)) * 0x94D049BB133111EB) & _MASK
        r ^= r >> 31
        return ((r >> 11) + 0.5) * (1.0 / 9007199254740992.0)

    while True:
        u, v = uniform(), uniform()
        yield math.sqrt(-2.0 * math.log(u)) * math.cos(6.283185307179586 * v)

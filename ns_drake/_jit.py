"""``jit``: numba's ``njit(cache=True)`` when numba is installed, else the identity.

The controllers' 4 kHz update runs through a handful of small matrix functions; compiled,
they cost microseconds instead of the ~10 us numpy spends per call on a 5 x 6 matrix
(measured in scripts/benchmark.py). The same source runs as plain numpy without numba,
so results never depend on it. Set NS_DRAKE_NO_JIT=1 to force plain numpy.
"""

from __future__ import annotations

import os

try:
    if os.environ.get("NS_DRAKE_NO_JIT"):
        raise ImportError("disabled by NS_DRAKE_NO_JIT")
    from numba import njit

    HAVE_NUMBA = True
except ImportError:
    HAVE_NUMBA = False
    njit = None


def jit(fn):
    """Compiles ``fn`` (cached on disk) when numba is available."""
    if njit is None:
        return fn
    return njit(cache=True)(fn)

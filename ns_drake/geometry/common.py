"""Smooth building blocks and inversions shared by both replicas' closed forms.

Both plateaus (``geometry.contact`` and ``geometry.knee``) are sums of Gaussians and quintic
smoothsteps, so their surfaces are C2 everywhere and the hydroelastic contact meets no crease;
both femurs' design rules invert a monotone closed form (force -> depth, stiffness ->
modulus) by bisection. Written once here, pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "gauss",
    "smoothstep5",
    "edge_rise",
    "bisect_increasing",
    "invert_increasing",
    "log_bisect_increasing",
    "central_slope",
]


def gauss(u: np.ndarray) -> np.ndarray:
    """Unnormalised Gaussian exp(-u^2 / 2) of a coordinate already divided by its sigma."""
    return np.exp(-0.5 * u * u)


def smoothstep5(t: np.ndarray) -> np.ndarray:
    """Quintic smoothstep on [0, 1]: 0 -> 1 with zero slope and curvature at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def edge_rise(x, y, length_x: float, width_y: float, band: float) -> np.ndarray:
    """0 inside a centred rectangle, rising to 1 across its outer ``band`` on every side.

    Each side rises with a quintic smoothstep from the band's inner edge to the rectangle's
    edge; 1 - (1 - sx)(1 - sy) joins them smoothly across the corner diagonals (a max() would
    crease). The contact plateau's walls and the knee plateau's rolled-down edges.
    """
    sx = smoothstep5((np.abs(x) - (0.5 * length_x - band)) / band)
    sy = smoothstep5((np.abs(y) - (0.5 * width_y - band)) / band)
    return 1.0 - (1.0 - sx) * (1.0 - sy)


def bisect_increasing(
    fn: Callable[[float], float], target: float, lo: float, hi: float, iterations: int
) -> float:
    """x in [lo, hi] with fn(x) = target for an increasing fn, by ``iterations`` halvings."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fn(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def invert_increasing(fn: Callable[[float], float], target: float, upper: float) -> float:
    """x in [0, upper] with fn(x) = target, for fn increasing (bisection to ~1e-30 of upper)."""
    return bisect_increasing(fn, target, 0.0, upper, 100)


def log_bisect_increasing(
    fn: Callable[[float], float], target: float, lo: float, hi: float
) -> float:
    """x in [lo, hi] with fn(x) = target for an increasing fn of a scale-free x (a modulus).

    Bisection on log x: both femurs' stiffness grows monotonically with the modulus at a
    fixed force (k ~ sqrt(E F)), over many decades.
    """
    log_x = bisect_increasing(
        lambda s: fn(math.exp(s)), target, math.log(lo), math.log(hi), iterations=200
    )
    return math.exp(log_x)


def central_slope(fn: Callable[[float], float], x: float, step: float) -> float:
    """dfn/dx at x by a central difference of ``step`` (far below the lengths involved)."""
    return float((fn(x + step) - fn(x - step)) / (2.0 * step))

"""Mass properties of bodies made of uniform-density primitives (cylinders, ellipsoids, boxes).

The replicas' SDFs state a mass, a COM and an inertia computed from the same primitives that
are drawn, so the visuals and the dynamics cannot drift apart. Each primitive is
(volume, centre, inertia per unit mass about its centre); ``composite`` spreads a total mass
over them by volume (overlaps counted twice, a few % effect on the inertia).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Solid", "cylinder_z", "ellipsoid", "box", "composite"]

# (volume [m^3], centre (3,) [m], inertia per unit mass about the centre (3, 3) [m^2]).
Solid = tuple[float, np.ndarray, np.ndarray]


def cylinder_z(radius: float, length: float, centre) -> Solid:
    """A cylinder along z."""
    i_t = (3.0 * radius**2 + length**2) / 12.0
    return (
        math.pi * radius**2 * length,
        np.asarray(centre, float),
        np.diag([i_t, i_t, 0.5 * radius**2]),
    )


def ellipsoid(semi_axes, centre) -> Solid:
    """A solid, axis-aligned ellipsoid."""
    a, b, c = semi_axes
    unit = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 5.0
    return 4.0 / 3.0 * math.pi * a * b * c, np.asarray(centre, float), unit


def box(size, centre) -> Solid:
    """An axis-aligned box of edge lengths ``size``."""
    lx, ly, lz = size
    unit = np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2]) / 12.0
    return lx * ly * lz, np.asarray(centre, float), unit


def composite(parts: Sequence[Solid], mass: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of primitives of equal density and total ``mass``."""
    volume = sum(v for v, _, _ in parts)
    masses = [mass * v / volume for v, _, _ in parts]
    com = sum(m * ctr for m, (_, ctr, _) in zip(masses, parts, strict=True)) / mass
    inertia = np.zeros((3, 3))
    for m, (_, ctr, unit) in zip(masses, parts, strict=True):
        r = ctr - com
        inertia += m * unit + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia

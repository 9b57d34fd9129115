"""Closed heightfield slabs and their Wavefront OBJ text (both tibial plateaus).

Drake's rigid-hydroelastic mesh geometry needs a closed, outward-oriented surface, so each
plateau's height function (``ns_drake.geometry``) is sampled on a regular grid and closed
with vertical sides and a flat bottom. The OBJ text has fixed formatting, so the committed
file can be checked byte for byte.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["grid", "heightfield_mesh", "heightfield_slab", "mesh_to_obj"]


def grid(length_x: float, width_y: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates (xs, ys) [m] of a regular grid over a centred length_x x width_y footprint."""
    nx = round(length_x / step) + 1
    ny = round(width_y / step) + 1
    xs = np.linspace(-0.5 * length_x, 0.5 * length_x, nx)
    ys = np.linspace(-0.5 * width_y, 0.5 * width_y, ny)
    return xs, ys


def heightfield_mesh(
    xs: np.ndarray, ys: np.ndarray, heights: np.ndarray, z_bottom: float
) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-oriented triangle mesh of a heightfield slab: (vertices, faces).

    ``heights[i, j]`` is the top surface at (xs[i], ys[j]) on a regular grid; the slab has
    vertical side walls down to a flat bottom at ``z_bottom``, fanned from a vertex at the
    grid's centre (a fan from a corner would create zero-area triangles along the two sides
    that meet at that corner). Faces are counter-clockwise seen from outside, 0-based.
    """
    nx, ny = len(xs), len(ys)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    top = np.column_stack([X.ravel(), Y.ravel(), np.asarray(heights, dtype=float).ravel()])

    def t(i, j):
        return i * ny + j

    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a, b, c, d = t(i, j), t(i + 1, j), t(i + 1, j + 1), t(i, j + 1)
    # Alternate the quad diagonal in a checkerboard so the triangulation has no preferred
    # direction (the surfaces and the logo path are symmetric in x and y).
    flip = (i + j) % 2 == 1
    tri1 = np.where(flip[:, None], np.column_stack([a, b, d]), np.column_stack([a, b, c]))
    tri2 = np.where(flip[:, None], np.column_stack([b, c, d]), np.column_stack([a, c, d]))
    top_faces = np.vstack([tri1, tri2])

    # Boundary ring of the top grid, counter-clockwise seen from +z.
    ring = (
        [(k, 0) for k in range(nx - 1)]
        + [(nx - 1, k) for k in range(ny - 1)]
        + [(k, ny - 1) for k in range(nx - 1, 0, -1)]
        + [(0, k) for k in range(ny - 1, 0, -1)]
    )
    ring_top = np.array([t(ii, jj) for ii, jj in ring])
    n_top = len(top)
    bottom = np.column_stack([top[ring_top, 0], top[ring_top, 1], np.full(len(ring), z_bottom)])
    ring_bot = n_top + np.arange(len(ring))
    centre = n_top + len(ring)
    centre_xy = [0.5 * (xs[0] + xs[-1]), 0.5 * (ys[0] + ys[-1])]
    vertices = np.vstack([top, bottom, [[*centre_xy, z_bottom]]])

    ta, tb = ring_top, np.roll(ring_top, -1)
    ba, bb = ring_bot, np.roll(ring_bot, -1)
    side_faces = np.vstack([np.column_stack([ta, ba, bb]), np.column_stack([ta, bb, tb])])
    bottom_faces = np.column_stack([np.full(len(ring), centre), bb, ba])
    faces = np.vstack([top_faces, side_faces, bottom_faces]).astype(np.int64)
    return vertices, faces


def heightfield_slab(
    height: Callable[[np.ndarray, np.ndarray], np.ndarray],
    length_x: float,
    width_y: float,
    step: float,
    z_bottom: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``heightfield_mesh`` of ``height(x, y)`` sampled on ``grid(length_x, width_y, step)``."""
    xs, ys = grid(length_x, width_y, step)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return heightfield_mesh(xs, ys, height(X, Y), z_bottom)


def mesh_to_obj(vertices: np.ndarray, faces: np.ndarray, header: str = "") -> str:
    """Wavefront OBJ text with fixed formatting (byte-reproducible; 1 um vertex precision)."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    # Rounding first and adding 0.0 turns -0.0 (and tiny negatives) into "0.000000".
    rounded = np.round(np.asarray(vertices, dtype=float), 6) + 0.0
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in rounded]
    lines += [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in faces]
    return "\n".join(lines) + "\n"

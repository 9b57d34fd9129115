"""Geometry of the contact experiment: the femur replica and the oversized tibia plateau.

The paper's contact task (Wilhelm et al. 2019, "Evaluation of the contact control") moves an
upscaled, 3D-printed femur replica over an upscaled rigid tibia plateau that is cornered by
rising walls. Its force-error peaks come from the geometry (contact switching between the two
femoral condyles on a curved, unknown surface), so this module defines that geometry from a
few documented parameters instead of a smooth plane:

- ``FemurReplicaParams`` / ``femur_replica_sdf``: a shaft and two compliant-hydroelastic
  ellipsoidal condyles (the lateral one slightly shorter), with a ``tcp`` frame between the
  condyles' distal-most points.
- ``PlateauParams`` / ``plateau_height`` / ``plateau_mesh`` / ``tibia_plateau_sdf``: a
  heightfield with two shallow concave compartments, a low intercondylar ridge and smoothly
  rising walls, closed into a watertight triangle mesh used as rigid-hydroelastic geometry.

The formulas live only here (pure numpy, no Drake) so that the model generator
(``scripts/make_contact_models.py``), the tests and the metrics all query the same surface.

Frames. Femur body frame F: origin on the mounting face welded to the robot flange, +z along
the tool axis away from the robot, +y towards the medial condyle, x anterior-posterior.
Plateau body frame P: z up, x anterior-posterior, y medial-lateral (+y medial), origin at the
mean depth of the two compartment centres. Turning F by pi about the y axis (tool axis pointing
down) puts the medial condyle over the medial compartment.

Contact stiffness. Drake's pressure field inside a compliant ellipsoid with semi-axes
(a, b, c) is p = E (1 - |S^-1 x|), S = diag(a, b, c). Pressed along c by a depth delta into a
rigid plane it gives (integrating p over the plane's section, t = delta / c)

    F(delta) = pi E (a b / c^2) delta^2 (1 - 2 t / 3),

i.e. F ~ pi E delta^2 for a sphere at small depth, and k = dF/ddelta = 2 sqrt(pi E F). The
default modulus is chosen with ``modulus_for_stiffness`` so that the two condyles, held at a
fixed orientation like on the robot, have dF/ddelta = 10 kN/m (the paper's c) at 30 N; the
values measured in Drake are listed at ``FemurReplicaParams.hydroelastic_modulus``.

Drake details that the SDF relies on (drake 1.51.1): the tags are those of
``drake:proximity_properties``; a rigid geometry must not carry ``drake:hydroelastic_modulus``
(ignored with a warning); the pair's ``relaxation_time`` is the SUM of both geometries' values,
each defaulting to 0.1 s, so the rigid plateau states 0; SAP ignores
``hunt_crossley_dissipation`` and Lagged ignores ``relaxation_time``, so both are given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FemurReplicaParams",
    "PlateauParams",
    "plateau_height",
    "plateau_mesh",
    "heightfield_mesh",
    "mesh_to_obj",
    "femur_replica_sdf",
    "tibia_plateau_sdf",
    "femur_mass_properties",
    "condyle_plane_force",
    "condyle_plane_depth",
    "femur_plane_force",
    "femur_plane_depth",
    "femur_plane_stiffness",
    "modulus_for_stiffness",
]

# Name of the ROS-style package (models/package.xml) that holds the generated files; the
# plateau SDF refers to its mesh through it so that the SDF text can also be loaded from a
# string (Parser.AddModelsFromString) once the package is registered.
PACKAGE_NAME = "ns_drake_models"
# Folder of the generated contact models inside the package.
PACKAGE_SUBDIR = "contact"


@dataclass(frozen=True)
class FemurReplicaParams:
    """Upscaled (~1.5x) femur replica: mounting disc, shaft and two ellipsoidal condyles.

    Lengths in m, measured in the femur body frame (see the module docstring).
    """

    model_name: str = "femur_replica"
    # Mounting disc on the flange (visual and mass only): radius and thickness.
    mount_radius: float = 0.040
    mount_thickness: float = 0.008
    # Shaft (visual and mass only) from the mounting face to the condyles: a human femoral
    # shaft is ~27 mm across, x1.5 gives ~40 mm.
    shaft_radius: float = 0.020
    shaft_length: float = 0.120
    # Condyle semi-axes: anterior-posterior (x), medial-lateral (y), along the tool axis (z).
    condyle_semi_axes: tuple[float, float, float] = (0.030, 0.020, 0.025)
    # Medial condyle centre at +y, lateral at -y, this far from the shaft axis.
    condyle_half_spacing: float = 0.025
    # Medial condyle centre along the tool axis (its distal-most point is this + semi-axis z).
    medial_condyle_center_z: float = 0.125
    # The lateral condyle is this much shorter (its centre sits this much closer to the
    # flange), so that on a curved surface the load switches between one and two condyles.
    lateral_condyle_shortening: float = 0.002
    # Total mass; uniform density over the primitives (overlaps counted twice, a <5 % effect).
    mass: float = 0.6
    # Hydroelastic modulus of the condyles [Pa]: modulus_for_stiffness(10e3, 30.0) = 1.997e5,
    # rounded. The pair held at fixed orientation on a rigid plane then has dF/ddelta = 10 kN/m
    # at 30 N (the paper's c). Measured in Drake 1.51.1 with the tessellation below (secant
    # over 20-40 N, tests/test_contact_models.py): held level on a plane 9.6 kN/m (medial depth
    # 5.9-8.0 mm; the faceted tip sits ~0.5 mm deeper than the exact ellipsoid), free femur
    # on the two compartments 10.0 kN/m (depth 4.8-6.8 mm). Plain number in the SDF so that a
    # station can substitute it.
    hydroelastic_modulus: float = 2.0e5
    # Resolution hint [m] of the condyles' tetrahedral mesh. Drake refines an ellipsoid in
    # discrete levels (measured for these semi-axes: hint 0.012-0.0225 m gives 128 tetrahedra,
    # 0.006-0.0115 m gives 512, 0.0055 m and below 2048 or more).
    # 128 keeps force-depth and force-position smooth (no kinks, monotonic k) at ~2.5 ms per
    # contact query on the plateau mesh; 512 is 6 % closer to the exact ellipsoid force but
    # costs ~7 ms, i.e. twice the wall time of every contact simulation.
    mesh_resolution_hint: float = 0.015
    # Hunt-Crossley dissipation [s/m] (used by the TAMSI/Similar/Lagged approximations):
    # 2 * relaxation_time / depth(30 N) = 2 * 0.002 / 0.0069, so that both the HC and the
    # SAP (linear, relaxation time) models give the same damping near 30 N.
    hunt_crossley_dissipation: float = 0.6
    # Linear dissipation time [s] (used by SAP). Drake sums both bodies' values with a default
    # of 0.1 s each, so the plateau declares 0 and this is the pair's value: a short time keeps
    # the contact close to the spring that the paper's force law assumes.
    relaxation_time: float = 0.002
    # Coulomb friction of printed PLA on printed PLA (dry, smooth): Drake combines both bodies'
    # values as 2 mu1 mu2 / (mu1 + mu2), so equal values give the pair this value.
    mu_dynamic: float = 0.2
    mu_static: float = 0.2
    # Bone-white colour (RGBA).
    rgba: tuple[float, float, float, float] = (0.93, 0.90, 0.80, 1.0)

    @property
    def medial_center(self) -> np.ndarray:
        """Medial condyle centre in the femur frame."""
        return np.array([0.0, self.condyle_half_spacing, self.medial_condyle_center_z])

    @property
    def lateral_center(self) -> np.ndarray:
        """Lateral condyle centre in the femur frame."""
        z = self.medial_condyle_center_z - self.lateral_condyle_shortening
        return np.array([0.0, -self.condyle_half_spacing, z])

    @property
    def tcp(self) -> np.ndarray:
        """Midpoint between the two condyles' distal-most points, in the femur frame."""
        c = self.condyle_semi_axes[2]
        distal_m = self.medial_center + [0.0, 0.0, c]
        distal_l = self.lateral_center + [0.0, 0.0, c]
        return 0.5 * (distal_m + distal_l)


@dataclass(frozen=True)
class PlateauParams:
    """Oversized rigid tibia plateau with two compartments, a ridge and rising walls.

    Lengths in m, in the plateau frame (see the module docstring). The surface is a sum of
    smooth (C2 or better) terms, so it has no steps anywhere; the walls start outside the
    region |x| < 0.13, |y| < 0.09 in which the logo path is driven.
    """

    model_name: str = "tibia_plateau"
    # Footprint: x (anterior-posterior) by y (medial-lateral).
    length_x: float = 0.40
    width_y: float = 0.30
    # Heightfield grid step: 4 mm gives 16k triangles in all and ~230 under each contact
    # patch (contact cost grows with the faces), while a dish (sigma 28-55 mm) spans tens of
    # cells, so the facets deviate from the formula by < 0.05 mm there (0.6 mm on the walls).
    grid_step: float = 0.004
    # Bottom face of the closed mesh, below the frame origin.
    bottom_depth: float = 0.030
    # Compartments: Gaussian dishes centred at x = compartment_center_x and the given y
    # (medial at +y), elongated along x like the human plateau. Sized to cover most of the
    # logo region, so that the load share between the condyles changes along the whole path
    # (measured with the default femur, femur held level: lateral share 0-58 % at 10 N,
    # 21-52 % at 50 N; 0 % means single-condyle contact).
    compartment_center_x: float = 0.0
    medial_center_y: float = 0.040
    lateral_center_y: float = -0.040
    compartment_sigma_x: float = 0.055
    compartment_sigma_y: float = 0.028
    # Dish depths below the surrounding rim: the medial compartment is the deeper one.
    medial_depth: float = 0.004
    lateral_depth: float = 0.003
    # Intercondylar ridge along x between the compartments (a Gaussian bump).
    ridge_height: float = 0.002
    ridge_sigma_x: float = 0.060
    ridge_sigma_y: float = 0.010
    # Walls: rise by wall_height over the outer wall_width of every edge, with a quintic
    # smoothstep (zero slope and curvature at its foot), combined smoothly in the corners.
    wall_width: float = 0.025
    wall_height: float = 0.020
    # Nominal mass of the printed plateau (it is welded to the world, so it only matters for
    # completeness of the SDF).
    mass: float = 2.0
    # Friction (see FemurReplicaParams.mu_dynamic) and relaxation time: 0 so that the pair's
    # relaxation time is the femur's (Drake sums both, defaulting to 0.1 s each).
    mu_dynamic: float = 0.2
    mu_static: float = 0.2
    relaxation_time: float = 0.0
    # Bone/grey colour distinct from the femur (RGBA).
    rgba: tuple[float, float, float, float] = (0.75, 0.72, 0.65, 1.0)
    # Mesh file name, next to the SDF in models/contact/ (the SDF refers to it as
    # package://ns_drake_models/contact/<mesh_file>).
    mesh_file: str = "tibia_plateau.obj"


def _smoothstep5(t: np.ndarray) -> np.ndarray:
    """Quintic smoothstep on [0, 1]: 0 -> 1 with zero slope and curvature at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def _gauss(u: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * u * u)


def _raw_height(x: np.ndarray, y: np.ndarray, p: PlateauParams) -> np.ndarray:
    along_x = _gauss((x - p.compartment_center_x) / p.compartment_sigma_x)
    dishes = along_x * (
        p.medial_depth * _gauss((y - p.medial_center_y) / p.compartment_sigma_y)
        + p.lateral_depth * _gauss((y - p.lateral_center_y) / p.compartment_sigma_y)
    )
    ridge = p.ridge_height * _gauss(x / p.ridge_sigma_x) * _gauss(y / p.ridge_sigma_y)
    # Wall coordinate: 0 at the wall's foot, 1 at the outer edge.
    sx = _smoothstep5((np.abs(x) - (0.5 * p.length_x - p.wall_width)) / p.wall_width)
    sy = _smoothstep5((np.abs(y) - (0.5 * p.width_y - p.wall_width)) / p.wall_width)
    # 1 - (1 - sx)(1 - sy) is smooth across the corner diagonals (a max() would crease).
    walls = p.wall_height * (1.0 - (1.0 - sx) * (1.0 - sy))
    return -dishes + ridge + walls


def plateau_height(x, y, params: PlateauParams | None = None) -> np.ndarray:
    """True surface height z(x, y) of the plateau in its body frame (vectorized, broadcasts).

    z = 0 is the mean of the heights at the two compartment centres.
    """
    p = params or PlateauParams()
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    cx = np.array([p.compartment_center_x, p.compartment_center_x])
    cy = np.array([p.medial_center_y, p.lateral_center_y])
    offset = float(np.mean(_raw_height(cx, cy, p)))
    return _raw_height(x, y, p) - offset


def _grid_counts(p: PlateauParams) -> tuple[int, int]:
    nx = round(p.length_x / p.grid_step) + 1
    ny = round(p.width_y / p.grid_step) + 1
    return nx, ny


def heightfield_mesh(
    xs: np.ndarray, ys: np.ndarray, heights: np.ndarray, z_bottom: float
) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-oriented triangle mesh of a heightfield slab: (vertices, faces).

    ``heights[i, j]`` is the top surface at (xs[i], ys[j]) on a regular grid; the slab has
    vertical side walls down to a flat bottom at ``z_bottom``, fanned from a vertex at the
    grid's centre (a fan from a corner would create zero-area triangles along the two sides
    that meet at that corner). Faces are counter-clockwise seen from outside, 0-based.
    Shared by the contact experiment's plateau and the knee's tibial plateau.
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
    # direction (the surface and the logo path are symmetric in x and y).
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


def plateau_mesh(params: PlateauParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-oriented triangle mesh of the plateau: (vertices (N, 3), faces (M, 3)).

    Heightfield top on a regular grid, vertical side walls down to a flat bottom (see
    ``heightfield_mesh``). Faces are counter-clockwise seen from outside, 0-based indices.
    """
    p = params or PlateauParams()
    nx, ny = _grid_counts(p)
    xs = np.linspace(-0.5 * p.length_x, 0.5 * p.length_x, nx)
    ys = np.linspace(-0.5 * p.width_y, 0.5 * p.width_y, ny)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return heightfield_mesh(xs, ys, plateau_height(X, Y, p), -p.bottom_depth)


def mesh_to_obj(vertices: np.ndarray, faces: np.ndarray, header: str = "") -> str:
    """Wavefront OBJ text with fixed formatting (byte-reproducible; 1 um vertex precision)."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    # Rounding first and adding 0.0 turns -0.0 (and tiny negatives) into "0.000000".
    rounded = np.round(np.asarray(vertices, dtype=float), 6) + 0.0
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in rounded]
    lines += [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in faces]
    return "\n".join(lines) + "\n"


def _fmt(value: float) -> str:
    """Readable, deterministic text of a float for the SDF (rounded to 1e-9, no -0.0)."""
    return repr(round(float(value), 9) + 0.0)


def _vec(values) -> str:
    return " ".join(_fmt(v) for v in values)


def femur_mass_properties(params: FemurReplicaParams | None = None):
    """Mass, COM and rotational inertia about the COM (femur frame) of the replica.

    Uniform density over the mounting disc, shaft cylinder and two solid ellipsoids, scaled to
    the given total mass. Returns (mass, p_FoFcm (3,), I_Fcm_F (3, 3)).
    """
    p = params or FemurReplicaParams()
    a, b, c = p.condyle_semi_axes
    parts = []  # (volume, centre, inertia per unit mass about the part's centre)
    for radius, length, z0 in (
        (p.mount_radius, p.mount_thickness, 0.5 * p.mount_thickness),
        (p.shaft_radius, p.shaft_length, 0.5 * p.shaft_length),
    ):
        i_t = (3.0 * radius**2 + length**2) / 12.0
        parts.append(
            (
                math.pi * radius**2 * length,
                np.array([0.0, 0.0, z0]),
                np.diag([i_t, i_t, 0.5 * radius**2]),
            )
        )
    unit_ellipsoid = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 5.0
    for centre in (p.medial_center, p.lateral_center):
        parts.append((4.0 / 3.0 * math.pi * a * b * c, centre, unit_ellipsoid))
    volume = sum(v for v, _, _ in parts)
    masses = [p.mass * v / volume for v, _, _ in parts]
    com = sum(m * ctr for m, (_, ctr, _) in zip(masses, parts, strict=True)) / p.mass
    inertia = np.zeros((3, 3))
    for m, (_, ctr, unit) in zip(masses, parts, strict=True):
        r = ctr - com
        inertia += m * unit + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return p.mass, com, inertia


def condyle_plane_force(depth, modulus: float, semi_axes) -> np.ndarray:
    """Normal force of one compliant ellipsoid pressed along its c axis into a rigid plane.

    Exact for Drake's ellipsoid pressure field (see the module docstring); 0 for depth <= 0.
    """
    a, b, c = semi_axes
    t = np.clip(np.asarray(depth, dtype=float) / c, 0.0, 1.0)
    return math.pi * modulus * a * b * t * t * (1.0 - 2.0 * t / 3.0)


def femur_plane_force(depth, params: FemurReplicaParams | None = None, modulus=None):
    """Total force of both condyles held at fixed orientation, the medial one ``depth`` deep."""
    p = params or FemurReplicaParams()
    e = p.hydroelastic_modulus if modulus is None else modulus
    depth = np.asarray(depth, dtype=float)
    lateral = depth - p.lateral_condyle_shortening
    return condyle_plane_force(depth, e, p.condyle_semi_axes) + condyle_plane_force(
        lateral, e, p.condyle_semi_axes
    )


def _invert_monotonic(fn, target: float, upper: float) -> float:
    """x in [0, upper] with fn(x) = target, for fn increasing (bisection to ~1e-30 of upper)."""
    lo, hi = 0.0, upper
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fn(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def condyle_plane_depth(force: float, modulus: float, semi_axes) -> float:
    """Depth [m] at which one condyle (see condyle_plane_force) carries ``force``."""
    return _invert_monotonic(
        lambda d: condyle_plane_force(d, modulus, semi_axes), force, semi_axes[2]
    )


def femur_plane_depth(
    force: float, params: FemurReplicaParams | None = None, modulus=None
) -> float:
    """Medial depth [m] at which both condyles, held level on a plane, carry ``force``."""
    p = params or FemurReplicaParams()
    e = p.hydroelastic_modulus if modulus is None else modulus
    return _invert_monotonic(lambda d: femur_plane_force(d, p, e), force, p.condyle_semi_axes[2])


def femur_plane_stiffness(force: float, params: FemurReplicaParams | None = None, modulus=None):
    """dF/ddepth [N/m] of both condyles on a rigid plane at total normal force ``force``."""
    p = params or FemurReplicaParams()
    e = p.hydroelastic_modulus if modulus is None else modulus
    d = femur_plane_depth(force, p, e)
    h = 1e-7  # Central difference step [m], far below any geometric length.
    return float((femur_plane_force(d + h, p, e) - femur_plane_force(d - h, p, e)) / (2 * h))


def modulus_for_stiffness(
    stiffness: float, force: float, params: FemurReplicaParams | None = None
) -> float:
    """Hydroelastic modulus [Pa] giving ``stiffness`` dF/ddepth at total force ``force``.

    For a fixed force the stiffness grows monotonically with the modulus (k ~ sqrt(E F)), so
    a bisection on log E converges.
    """
    p = params or FemurReplicaParams()
    lo, hi = math.log(1e3), math.log(1e10)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if femur_plane_stiffness(force, p, math.exp(mid)) < stiffness:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


def _proximity_block(
    indent: str,
    *,
    compliant: bool,
    modulus: float | None = None,
    resolution_hint: float | None = None,
    hunt_crossley: float | None = None,
    relaxation_time: float,
    mu_dynamic: float,
    mu_static: float,
) -> str:
    rows = ["<drake:compliant_hydroelastic/>" if compliant else "<drake:rigid_hydroelastic/>"]
    if modulus is not None:
        rows.append(f"<drake:hydroelastic_modulus>{_fmt(modulus)}</drake:hydroelastic_modulus>")
    if resolution_hint is not None:
        rows.append(
            f"<drake:mesh_resolution_hint>{_fmt(resolution_hint)}</drake:mesh_resolution_hint>"
        )
    if hunt_crossley is not None:
        rows.append(
            f"<drake:hunt_crossley_dissipation>{_fmt(hunt_crossley)}"
            "</drake:hunt_crossley_dissipation>"
        )
    rows.append(f"<drake:relaxation_time>{_fmt(relaxation_time)}</drake:relaxation_time>")
    rows.append(f"<drake:mu_dynamic>{_fmt(mu_dynamic)}</drake:mu_dynamic>")
    rows.append(f"<drake:mu_static>{_fmt(mu_static)}</drake:mu_static>")
    inner = "".join(f"{indent}  {r}\n" for r in rows)
    return f"{indent}<drake:proximity_properties>\n{inner}{indent}</drake:proximity_properties>\n"


def _material(indent: str, rgba) -> str:
    return (
        f"{indent}<material>\n"
        f"{indent}  <diffuse>{_vec(rgba)}</diffuse>\n"
        f"{indent}  <ambient>{_vec(rgba)}</ambient>\n"
        f"{indent}</material>\n"
    )


def _inertial(indent: str, mass: float, com, inertia) -> str:
    i = inertia
    return (
        f"{indent}<inertial>\n"
        f"{indent}  <pose>{_vec(com)} 0 0 0</pose>\n"
        f"{indent}  <mass>{_fmt(mass)}</mass>\n"
        f"{indent}  <inertia>\n"
        f"{indent}    <ixx>{i[0, 0]:.6e}</ixx><ixy>{i[0, 1]:.6e}</ixy><ixz>{i[0, 2]:.6e}</ixz>\n"
        f"{indent}    <iyy>{i[1, 1]:.6e}</iyy><iyz>{i[1, 2]:.6e}</iyz><izz>{i[2, 2]:.6e}</izz>\n"
        f"{indent}  </inertia>\n"
        f"{indent}</inertial>\n"
    )


_SDF_HEADER = '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'


def femur_replica_sdf(params: FemurReplicaParams | None = None) -> str:
    """SDFormat text of the femur replica (one link, primitives only, no external files)."""
    p = params or FemurReplicaParams()
    mass, com, inertia = femur_mass_properties(p)
    ind = "      "
    name = p.model_name
    out = [
        _SDF_HEADER,
        "  <!-- Generated by scripts/make_contact_models.py from\n"
        "       ns_drake.geometry.FemurReplicaParams; do not edit. -->\n",
        f'  <model name="{name}">\n',
        f'    <link name="{name}">\n',
        "      <!-- Frame origin: mounting face on the flange; +z along the tool axis, away\n"
        "           from the robot; +y towards the medial condyle. Uniform density;\n"
        f"           COM at z = {_fmt(com[2])} m, y = {_fmt(com[1])} m. -->\n",
        _inertial(ind, mass, com, inertia),
    ]
    for vis_name, radius, length in (
        ("mount", p.mount_radius, p.mount_thickness),
        ("shaft", p.shaft_radius, p.shaft_length),
    ):
        out += [
            f'{ind}<visual name="{vis_name}_visual">\n',
            f"{ind}  <pose>0 0 {_fmt(0.5 * length)} 0 0 0</pose>\n",
            f"{ind}  <geometry><cylinder><radius>{_fmt(radius)}</radius>"
            f"<length>{_fmt(length)}</length></cylinder></geometry>\n",
            _material(ind + "  ", p.rgba),
            f"{ind}</visual>\n",
        ]
    radii = (
        f"<geometry><ellipsoid><radii>{_vec(p.condyle_semi_axes)}</radii></ellipsoid></geometry>"
    )
    for side, centre in (("medial", p.medial_center), ("lateral", p.lateral_center)):
        pose = f"<pose>{_vec(centre)} 0 0 0</pose>"
        out += [
            f'{ind}<visual name="{side}_condyle_visual">\n',
            f"{ind}  {pose}\n",
            f"{ind}  {radii}\n",
            _material(ind + "  ", p.rgba),
            f"{ind}</visual>\n",
            f'{ind}<collision name="{side}_condyle">\n',
            f"{ind}  {pose}\n",
            f"{ind}  {radii}\n",
            _proximity_block(
                ind + "  ",
                compliant=True,
                modulus=p.hydroelastic_modulus,
                resolution_hint=p.mesh_resolution_hint,
                hunt_crossley=p.hunt_crossley_dissipation,
                relaxation_time=p.relaxation_time,
                mu_dynamic=p.mu_dynamic,
                mu_static=p.mu_static,
            ),
            f"{ind}</collision>\n",
        ]
    out += [
        "    </link>\n",
        "    <!-- Tool centre point: midpoint of the condyles' distal-most points. -->\n",
        f'    <frame name="tcp" attached_to="{name}">\n',
        f"      <pose>{_vec(p.tcp)} 0 0 0</pose>\n",
        "    </frame>\n",
        "  </model>\n",
        "</sdf>\n",
    ]
    return "".join(out)


def tibia_plateau_sdf(params: PlateauParams | None = None) -> str:
    """SDFormat text of the plateau; the mesh is referenced through the models package."""
    p = params or PlateauParams()
    name = p.model_name
    uri = f"package://{PACKAGE_NAME}/{PACKAGE_SUBDIR}/{p.mesh_file}"
    # Box inertia of the footprint and mean thickness (the body is welded; completeness only).
    lx, ly, lz = p.length_x, p.width_y, p.bottom_depth
    inertia = np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2]) * p.mass / 12.0
    com = (0.0, 0.0, -0.5 * p.bottom_depth)
    ind = "      "
    geometry = f"<geometry><mesh><uri>{uri}</uri></mesh></geometry>"
    return "".join(
        [
            _SDF_HEADER,
            "  <!-- Generated by scripts/make_contact_models.py from\n"
            "       ns_drake.geometry.PlateauParams; do not edit. -->\n",
            f'  <model name="{name}">\n',
            f'    <link name="{name}">\n',
            "      <!-- Frame origin at the mean compartment depth; z up, x anterior-posterior,\n"
            "           y medial-lateral (+y medial). Weld this link to the world. -->\n",
            _inertial(ind, p.mass, com, inertia),
            f'{ind}<visual name="surface_visual">\n',
            f"{ind}  {geometry}\n",
            _material(ind + "  ", p.rgba),
            f"{ind}</visual>\n",
            f'{ind}<collision name="surface">\n',
            f"{ind}  {geometry}\n",
            _proximity_block(
                ind + "  ",
                compliant=False,
                relaxation_time=p.relaxation_time,
                mu_dynamic=p.mu_dynamic,
                mu_static=p.mu_static,
            ),
            f"{ind}</collision>\n",
            "    </link>\n",
            "  </model>\n",
            "</sdf>\n",
        ]
    )

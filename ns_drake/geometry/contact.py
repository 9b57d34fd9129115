"""Geometry of the contact experiment: the femur replica and the oversized tibia plateau.

The paper's contact task (Wilhelm et al. 2019, "Evaluation of the contact control") moves an
upscaled, 3D-printed femur replica over an upscaled rigid tibia plateau that is cornered by
rising walls. Its force-error peaks come from the geometry (contact switching between the two
femoral condyles on a curved, unknown surface), so this module defines that geometry from a
few documented parameters instead of a smooth plane:

- ``FemurReplicaParams``: a shaft and two compliant-hydroelastic ellipsoidal condyles (the
  lateral one slightly shorter), with a ``tcp`` frame between the condyles' distal-most points.
- ``PlateauParams`` / ``plateau_height``: a heightfield with two shallow concave compartments,
  a low intercondylar ridge and smoothly rising walls.
- ``femur_plane_force`` / ``femur_plane_depth`` / ``femur_plane_stiffness`` /
  ``modulus_for_stiffness``: the condyles' contact in closed form (below).

The formulas live only here (pure numpy, no Drake) so that the model generator
(``scripts/make_models.py``, which renders them to ``models/contact/`` with
``scripts/modelgen/contact.py``), the tests and the metrics all query the same surface.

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ns_drake.geometry.common import (
    central_slope,
    edge_rise,
    gauss,
    invert_increasing,
    log_bisect_increasing,
)

__all__ = [
    "FemurReplicaParams",
    "PlateauParams",
    "plateau_height",
    "condyle_plane_force",
    "condyle_plane_depth",
    "femur_plane_force",
    "femur_plane_depth",
    "femur_plane_stiffness",
    "modulus_for_stiffness",
]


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
    # over 20-40 N, tests/test_contact_models.py): held level on a plane 9.3 kN/m (medial depth
    # 7.8-10.0 mm; the faceted tip sits ~1.7 mm deeper than the exact ellipsoid), free femur
    # on the two compartments 9.8-10.0 kN/m (depth 6.7-8.8 mm). The contact scenario uses
    # 2.17e5 instead, which gives this mesh the 128-tetrahedra mesh's stiffness at 2.0e5 (held
    # on a plane 9.6 kN/m; see mesh_resolution_hint). Plain number in the SDF so that a
    # station can substitute it.
    hydroelastic_modulus: float = 2.0e5
    # Resolution hint [m] of the condyles' tetrahedral mesh. Drake refines an ellipsoid in
    # discrete levels (measured for these semi-axes: hint 0.023-0.03 m gives 32 tetrahedra,
    # 0.012-0.0225 m 128, 0.006-0.0115 m 512, 0.045 m the bare octahedron).
    # 32 is the coarsest level that keeps the force-depth curve: its faceted tip sits 1.7 mm
    # inside the ellipsoid and its field is softer, which the contact scenario's modulus
    # (2.17e5 Pa in default.yaml) makes up. On a plane the curve, shifted by the 1.7 mm, is
    # then the 128-tetrahedra mesh's at 2.0e5 within 1.4 % over 10-50 N (secant stiffness
    # per 10 N within 3.5 %; held level on the plateau -4 to +7 %). The contact plant step
    # on the 8 mm plateau grid is 0.8 ms instead of 1.8 (128) or 2.8 (128 on the 4 mm grid),
    # and the paper-length run's Table 1 measures stay within 2 % of the 128/4 mm ones.
    mesh_resolution_hint: float = 0.03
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
    # Heightfield grid step: 8 mm gives 4.3k triangles in all and ~100 contact polygons under
    # each condyle (the contact query and SAP cost grow with them), while a dish (sigma 28-55
    # mm) still spans 7-14 cells, so the facets deviate from the formula by < 0.15 mm where the
    # logo is driven (2.1 mm on the walls). Measured against 4 mm (16k triangles, ~210
    # polygons per condyle, < 0.05 mm): the contact plant step 1.7 vs 2.7 ms, the paper-length
    # contact run's Table 1 measures within 0.1 %, the mean contact force 17.37 vs 17.34 N.
    grid_step: float = 0.008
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


def _raw_height(x: np.ndarray, y: np.ndarray, p: PlateauParams) -> np.ndarray:
    along_x = gauss((x - p.compartment_center_x) / p.compartment_sigma_x)
    dishes = along_x * (
        p.medial_depth * gauss((y - p.medial_center_y) / p.compartment_sigma_y)
        + p.lateral_depth * gauss((y - p.lateral_center_y) / p.compartment_sigma_y)
    )
    ridge = p.ridge_height * gauss(x / p.ridge_sigma_x) * gauss(y / p.ridge_sigma_y)
    walls = p.wall_height * edge_rise(x, y, p.length_x, p.width_y, p.wall_width)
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


def condyle_plane_depth(force: float, modulus: float, semi_axes) -> float:
    """Depth [m] at which one condyle (see condyle_plane_force) carries ``force``."""
    return invert_increasing(
        lambda d: condyle_plane_force(d, modulus, semi_axes), force, semi_axes[2]
    )


def femur_plane_depth(
    force: float, params: FemurReplicaParams | None = None, modulus=None
) -> float:
    """Medial depth [m] at which both condyles, held level on a plane, carry ``force``."""
    p = params or FemurReplicaParams()
    e = p.hydroelastic_modulus if modulus is None else modulus
    return invert_increasing(lambda d: femur_plane_force(d, p, e), force, p.condyle_semi_axes[2])


def femur_plane_stiffness(force: float, params: FemurReplicaParams | None = None, modulus=None):
    """dF/ddepth [N/m] of both condyles on a rigid plane at total normal force ``force``."""
    p = params or FemurReplicaParams()
    e = p.hydroelastic_modulus if modulus is None else modulus
    d = femur_plane_depth(force, p, e)
    # Central difference step [m], far below any geometric length.
    return central_slope(lambda x: femur_plane_force(x, p, e), d, 1e-7)


def modulus_for_stiffness(
    stiffness: float, force: float, params: FemurReplicaParams | None = None
) -> float:
    """Hydroelastic modulus [Pa] giving ``stiffness`` dF/ddepth at total force ``force``.

    For a fixed force the stiffness grows monotonically with the modulus (k ~ sqrt(E F)), so
    a bisection on log E converges.
    """
    p = params or FemurReplicaParams()
    return log_bisect_increasing(lambda e: femur_plane_stiffness(force, p, e), stiffness, 1e3, 1e10)

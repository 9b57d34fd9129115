"""Geometry of the knee experiment: an original-size right-knee replica (femur and tibia).

The paper's multi-force experiment (Wilhelm et al. 2019, "Multi-force control with position
prioritization", Fig. 5) flexes an additive-manufactured, ORIGINAL-SIZE human knee replica:
the femur is rigidly attached to the robot's tip, the tibia is fixed, and ropes mimic the
cruciate and collateral ligaments. The paper gives no dimensions, so this module defines the
replica from a few documented anatomical parameters (pure numpy, no Drake), and
``scripts/make_knee_models.py`` renders it to ``models/knee/``:

- ``KneeFemurParams`` / ``femur_sdf``: a mounting disc, a visual shaft and metaphysis, and two
  compliant-hydroelastic ellipsoidal condyles (the only collision geometry of the femur).
- ``KneeTibiaParams`` / ``knee_plateau_height`` / ``knee_plateau_mesh`` / ``tibia_sdf``: a
  rigid tibial plateau (concave medial dish, flatter lateral compartment, intercondylar
  eminence, rolled-down edges) closed into a watertight mesh, and a visual tibial shaft.
- ``LIGAMENT_INSERTIONS`` / ``ligament_lengths`` / ``ligament_reference_lengths``: ACL, PCL,
  MCL and LCL insertion points at approximate anatomical positions.
- ``flexion_rotation`` / ``FLEXION_AXIS_IN_KNEE_FRAME`` / ``femur_pose_in_tibia``: the flexion
  convention that the station, the controller and the tests share.

Frames (the interface the rest of ns_drake relies on; right knee):

- Knee frame K = the tibia's BODY frame: origin on the flexion axis midway between the
  condyles at 0 deg flexion; x anterior, y medial, z proximal (up). For a right knee,
  x anterior and z proximal make +y point to the subject's left, i.e. medial.
- Femur body frame F (model ``knee_femur``, body ``femur``): origin on the mounting face that
  is welded to the robot flange, +z along the femoral shaft away from the robot, towards the
  knee. Its frames ``knee_center`` and ``tcp`` (identical) sit at (0, 0, L) with roll pi, so
  their axes are anatomical like K's (x anterior, y medial, z proximal = towards the robot).
  At 0 deg flexion (the reference pose) ``knee_center`` coincides with K.
- Flexion rotates the femur about the flexion axis through the origin. Positive flexion moves
  the femur's shaft (its proximal end) POSTERIOR (-x) relative to the fixed tibia, which for
  these axes is a right-handed rotation about -y: ``FLEXION_AXIS_IN_KNEE_FRAME = (0, -1, 0)``.

Contact. The condyle centres lie on the flexion axis, so flexing slides/rolls each condyle on
the plateau; their sagittal profile is slightly elliptical (anterior-posterior semi-axis a
larger than the proximal-distal one c), so the distal extent grows with flexion as
h(theta) = sqrt(a^2 sin^2 theta + c^2 cos^2 theta) (+0.13 mm at 11.5 deg, +2.3 mm at 60 deg)
and the contact point moves posterior (like femoral roll-back): a non-linear coupling between
the flexion task and the compression force that the controller has to absorb.

Contact stiffness. Drake's pressure field in a compliant ellipsoid S = diag(a, b, c) is
p = E (1 - |S^-1 x|). Cut by a rigid plane at depth delta along a direction in which the
ellipsoid's support distance is h, it gives (affine map of the sphere result)

    F(delta) = pi E a b c delta^2 (1 - 2 delta / (3 h)) / h^3,

i.e. F ~ pi E delta^2 per condyle for a sphere, (a b / c^2) pi E delta^2 at 0 deg flexion;
with both condyles loaded, k = dF/ddelta ~ 2 F / delta. The default modulus makes the closed
form give the paper's c = 250 kN/m at 20 N total (``modulus_for_knee_stiffness``); the
values measured in Drake are listed at ``KneeFemurParams.hydroelastic_modulus``.

Drake details the SDF relies on (drake 1.51.1): a rigid geometry carries no
``drake:hydroelastic_modulus``; SAP sums both geometries' ``relaxation_time`` (each 0.1 s if
unset), so the rigid plateau states 0; SAP ignores ``hunt_crossley_dissipation`` and Lagged
ignores ``relaxation_time``, so both are given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ns_drake.geometry.contact import (
    _SDF_HEADER,
    PACKAGE_NAME,
    _fmt,
    _inertial,
    _invert_monotonic,
    _material,
    _proximity_block,
    _smoothstep5,
    _vec,
    heightfield_mesh,
)

__all__ = [
    "PACKAGE_SUBDIR",
    "PAPER_STIFFNESS_N_PER_M",
    "NOMINAL_LOAD_N",
    "FLEXION_AXIS_IN_KNEE_FRAME",
    "LIGAMENT_INSERTIONS",
    "KneeFemurParams",
    "KneeTibiaParams",
    "KneeParams",
    "flexion_rotation",
    "knee_center_in_femur",
    "femur_pose_in_tibia",
    "plateau_contact_level",
    "knee_plateau_height",
    "knee_plateau_grid",
    "knee_plateau_mesh",
    "femur_sdf",
    "tibia_sdf",
    "femur_mass_properties",
    "tibia_mass_properties",
    "condyle_centers",
    "condyle_support_height",
    "condyle_lowest_points",
    "condyle_force",
    "knee_compression_force",
    "knee_compression_depth",
    "knee_compression_stiffness",
    "modulus_for_knee_stiffness",
    "ligament_lengths",
    "ligament_reference_lengths",
]

Vec3 = tuple[float, float, float]

# Folder of the generated knee models inside the ns_drake_models package (models/knee/).
PACKAGE_SUBDIR = "knee"

# The paper's PT2 stiffness c of the multi-force experiment (Table 2) [N/m]: the environment
# stiffness the controller is tuned for, so the replica's compression stiffness is designed
# to match it.
PAPER_STIFFNESS_N_PER_M = 250e3
# Total compression load at which the design stiffness holds [N]: the middle of the paper's
# 10-30 N force range.
NOMINAL_LOAD_N = 20.0

# Flexion axis in the knee frame K (x anterior, y medial, z proximal): positive flexion is a
# right-handed rotation of the femur about this axis through K's origin, which moves the
# femoral shaft posterior (-x) relative to the fixed tibia.
FLEXION_AXIS_IN_KNEE_FRAME: Vec3 = (0.0, -1.0, 0.0)

# Ligament insertions, name -> (femur point in the femur's knee_center frame, tibia point in
# the tibia's knee frame) [m], right knee, original size. Approximate anatomical positions,
# placed on this replica's geometry (condyle centres at y = +-22 mm on the flexion axis,
# condyle semi-axes 24 x 16 x 21 mm, joint line/plateau at z = -20.8 mm):
# - ACL: femoral footprint on the posterior-medial aspect (notch wall) of the LATERAL condyle
#   (y < 0), posterior and about level with the flexion axis; tibial footprint in the anterior
#   intercondylar area, slightly medial of the midline, anterior to the eminence. Girgis et
#   al. 1975 (Clin Orthop 106:216) report a mean ACL length of ~38 mm; here 32.8 mm.
# - PCL: femoral footprint on the lateral aspect (notch wall) of the MEDIAL condyle (y > 0),
#   anterior-distal in the notch in extension; tibial footprint in the posterior
#   intercondylar area, on the posterior tibial surface ~10 mm below the plateau (Girgis et
#   al. 1975: ~38 mm); here 40.1 mm. ACL and PCL cross in the sagittal projection.
# - MCL (superficial): femoral attachment just proximal (~3 mm) and posterior (~5 mm) of the
#   medial epicondyle, which lies near the flexion axis on the medial surface; tibial
#   attachment on the medial proximal tibia ~61 mm distal to the joint line (LaPrade et al.
#   2007, J Bone Joint Surg Am 89:2000); here 86.6 mm long.
# - LCL: femoral attachment just proximal (~1 mm) and posterior (~3 mm) of the lateral
#   epicondyle; fibular attachment on the lateral aspect of the fibular head, which lies
#   postero-lateral below the lateral plateau (LaPrade et al. 2003, Am J Sports Med 31:854,
#   mean length ~70 mm); here 59.8 mm, shorter because this replica's fibular head sits higher.
# The collateral femoral points lie within 5 mm of the flexion axis, so their lengths change
# little with flexion; the cruciates' femoral points lie 9-12 mm off it.
LIGAMENT_INSERTIONS: dict[str, tuple[Vec3, Vec3]] = {
    "acl": ((-0.011, -0.009, 0.002), (0.012, 0.003, -0.018)),
    "pcl": ((0.008, 0.009, -0.005), (-0.022, 0.000, -0.030)),
    "mcl": ((-0.005, 0.040, 0.003), (0.004, 0.026, -0.082)),
    "lcl": ((-0.003, -0.040, 0.001), (-0.012, -0.043, -0.058)),
}


@dataclass(frozen=True)
class KneeFemurParams:
    """Original-size distal femur replica on a flange adapter, with two condyles.

    Lengths in m. "Knee frame" coordinates are in the femur's knee_center frame (x anterior,
    y medial, z proximal); "body" coordinates in the femur body frame (see module docstring).
    """

    model_name: str = "knee_femur"
    body_name: str = "femur"
    # Distance from the mounting face to the knee centre along the body's +z: only the distal
    # femur is modelled (a human femur is ~0.45 m long); 0.20 m keeps the robot clear of the
    # tibia over the flexion range.
    knee_center_distance: float = 0.200
    # Flange adapter disc at the mounting face (visual and mass): radius and thickness.
    mount_radius: float = 0.040
    mount_thickness: float = 0.010
    # Femoral shaft (visual and mass only): a human mid-shaft is ~27 mm across.
    shaft_radius: float = 0.0135
    # Distal metaphysis (visual and mass only): an ellipsoid that joins the shaft to the
    # condyles, centred this far proximal of the knee centre, with these semi-axes (x, y, z in
    # the knee frame). It stays > 5 mm above the plateau over 0-60 deg of flexion.
    metaphysis_center_height: float = 0.015
    metaphysis_semi_axes: Vec3 = (0.020, 0.036, 0.030)
    # Condyle semi-axes: anterior-posterior (x), medial-lateral (y), proximal-distal (z). The
    # human femoral condyles have sagittal radii of ~20-25 mm and are ~30 mm wide.
    condyle_semi_axes: Vec3 = (0.024, 0.016, 0.021)
    # Medial condyle centre at +y, lateral at -y (knee frame), this far from the knee centre:
    # the condyles' centres are ~45 mm apart in an adult knee.
    condyle_half_spacing: float = 0.022
    # Condyle centres in the knee frame's x (anterior) and z (proximal): on the flexion axis,
    # so that flexion rolls/slides the condyles on the plateau.
    condyle_center_x: float = 0.0
    condyle_center_z: float = 0.0
    # Total mass: printed replica plus aluminium flange adapter (estimate). Uniform density
    # over the primitives (overlaps counted twice, a few % effect on the inertia).
    mass: float = 0.8
    # Hydroelastic modulus of the condyles [Pa]: modulus_for_knee_stiffness(250e3, 20.0)
    # = 1.443e8, rounded. The closed form then gives k = 250 kN/m at 20 N total (0 deg) with
    # 0.16 mm compression (236 kN/m at 30 deg, 214 at 60: h(theta) grows). Measured in Drake
    # 1.51.1 with the 512-tetrahedron condyles below (femur on a prismatic z joint at fixed
    # flexion, secant 15-25 N, SAP 1 ms, tests/test_knee_models.py): 241 / 252 / 246 / 223 /
    # 214 kN/m at 0 / 5 / 11.5 / 30 / 60 deg, 0.25-0.31 mm deep at 20 N (the tessellated tip
    # is a low pyramid, F ~ delta^3 at first, so it sinks deeper than the exact ellipsoid), the
    # medial condyle carrying 57-67 % (its dish conforms more). Plain number in the SDF so that
    # a station can substitute it.
    hydroelastic_modulus: float = 1.44e8
    # Resolution hint [m] of the condyles' tetrahedral mesh. Drake refines an ellipsoid in
    # discrete levels (measured for these semi-axes: 0.0095-0.018 m -> 128 tetrahedra,
    # 0.005-0.009 m -> 512, 0.0025-0.0045 m -> 2048); 0.007 m is the middle of the 512 band.
    # The design compression (~0.2 mm) is far below the 128-level facets (the tip pyramid is
    # 1.6 mm high): with 128 the measured stiffness is 117-191 kN/m and jumps with the flexion
    # angle as facets pass the contact; 512 (0.4 mm tip) gives 214-252 kN/m (above), 2048 gives
    # 234-284 kN/m. Wall time per simulated second of steady contact (SAP, 1 ms, this femur on
    # this plateau, loaded 2-core machine): 128 ~0.5 s, 512 ~0.5 s, 2048 ~0.75 s; the contact
    # patches are small, so the finer level costs little here (unlike the contact experiment's
    # 6 mm deep patches).
    mesh_resolution_hint: float = 0.007
    # Hunt-Crossley dissipation [s/m] (TAMSI/Similar/Lagged): relaxation_time * c / F at the
    # nominal point (0.002 s * 250 kN/m / 20 N), so that the HC and the SAP (relaxation time)
    # models give the same damping there.
    hunt_crossley_dissipation: float = 25.0
    # Linear dissipation time [s] (SAP). Drake sums both bodies' values with a default of
    # 0.1 s each, so the tibia declares 0 and this is the pair's value: a short time keeps the
    # contact close to the spring that the paper's force law assumes.
    relaxation_time: float = 0.002
    # Coulomb friction of printed PLA on printed PLA, slightly rough (no cartilage, no fluid);
    # Drake combines both bodies' values as 2 mu1 mu2 / (mu1 + mu2), equal values are kept.
    mu_dynamic: float = 0.3
    mu_static: float = 0.3
    # Bone-white colour (RGBA).
    rgba: tuple[float, float, float, float] = (0.93, 0.90, 0.80, 1.0)


@dataclass(frozen=True)
class KneeTibiaParams:
    """Original-size rigid tibial plateau on a visual tibial shaft.

    Lengths in m in the tibia body frame = knee frame (x anterior, y medial, z proximal). The
    plateau surface is a sum of smooth terms around a contact level just below the condyles'
    distal extent (see ``plateau_contact_level``).
    """

    model_name: str = "knee_tibia"
    body_name: str = "tibia"
    # Plateau footprint: x (anterior-posterior) by y (medial-lateral), centred on the knee
    # frame's z axis. An adult tibial plateau is ~75-80 mm wide and ~50-55 mm deep.
    length_x: float = 0.056
    width_y: float = 0.080
    # Heightfield grid step: 2 mm puts grid lines through the compartment centres (y = +-22 mm,
    # x = 0), resolves the dishes (sigma 10-16 mm) to < 0.01 mm and gives ~2700 triangles.
    grid_step: float = 0.002
    # Overlap of the condyles' distal extent with the plateau at the reference pose (0 deg,
    # knee_center on K): the condyles rest on the plateau slightly compressed. Between the
    # closed-form depth at 20 N (0.16 mm) and the 512-tetrahedron mesh's (~0.3 mm).
    nominal_compression: float = 0.0002
    # Compartment centres (the condyles' contact points at 0 deg), medial at +y.
    compartment_center_x: float = 0.0
    medial_center_y: float = 0.022
    lateral_center_y: float = -0.022
    # Compartment dishes: D (1 - exp(-(u^2 + v^2) / 2)) above the centre, u = dx / sigma_x,
    # v = dy / sigma_y. The human medial plateau is concave (~2-3 mm), the lateral one flat to
    # slightly convex; a shallow lateral dish keeps the lateral condyle seated. Where the
    # edges start to roll (14 mm from the centre along y, 24 mm along x) the medial rim
    # stands 1.9-2.0 mm and the lateral 0.75-0.8 mm above its centre. The dishes' curvature
    # radii at the centre (sigma^2 / D >= 33 mm) exceed the condyles' (b^2/c = 12 mm coronal,
    # a^2/c = 27 mm sagittal), so each condyle touches its dish at the bottom.
    medial_dish_depth: float = 0.0030
    lateral_dish_depth: float = 0.0012
    dish_sigma_x: float = 0.016
    dish_sigma_y: float = 0.010
    # Half-width [m] of the band around the midline over which the surface blends from the
    # lateral to the medial dish (quintic smoothstep: both dishes exact outside it).
    compartment_blend_half_width: float = 0.010
    # Intercondylar eminence: a ridge along x on the midline, this high above the blended
    # compartments, with a compact quintic profile of this half-width in y and a Gaussian
    # profile (sigma) in x centred at eminence_center_x. Its crest stands ~3 mm above its feet
    # (y = +-8 mm) and stays > 7 mm below the condyles' surfaces.
    eminence_height: float = 0.0025
    eminence_half_width: float = 0.008
    eminence_sigma_x: float = 0.012
    eminence_center_x: float = 0.0
    # Rolled-down edges: over the outer edge_roll_width of every side the surface drops by
    # edge_drop (quintic smoothstep, combined smoothly in the corners).
    edge_roll_width: float = 0.004
    edge_drop: float = 0.003
    # Thickness of the plateau slab below the contact level (bottom face of the closed mesh).
    plateau_thickness: float = 0.015
    # Tibial shaft below the slab (visual only): an adult mid-shaft is ~25 mm across.
    shaft_radius: float = 0.0125
    shaft_length: float = 0.200
    # Nominal mass of the printed tibia (welded to the world; SDF completeness only).
    mass: float = 1.0
    # Friction (see KneeFemurParams.mu_dynamic) and relaxation time: 0 so that the pair's
    # relaxation time is the femur's (Drake sums both, defaulting to 0.1 s each).
    mu_dynamic: float = 0.3
    mu_static: float = 0.3
    relaxation_time: float = 0.0
    # Bone tone slightly darker than the femur (RGBA).
    rgba: tuple[float, float, float, float] = (0.85, 0.82, 0.72, 1.0)
    # Mesh file next to the SDF in models/knee/ (referenced through the models package).
    mesh_file: str = "tibia_plateau.obj"


@dataclass(frozen=True)
class KneeParams:
    """The whole knee replica: femur, tibia and ligament insertions.

    ``ligament_insertions`` holds LIGAMENT_INSERTIONS as a tuple of (name, (femur, tibia))
    items so that the dataclass stays hashable; ``insertions`` gives it back as a dict.
    """

    femur: KneeFemurParams = field(default_factory=KneeFemurParams)
    tibia: KneeTibiaParams = field(default_factory=KneeTibiaParams)
    ligament_insertions: tuple[tuple[str, tuple[Vec3, Vec3]], ...] = tuple(
        LIGAMENT_INSERTIONS.items()
    )

    @property
    def insertions(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Ligament name -> (femur point in knee_center, tibia point in K) as arrays [m]."""
        return {
            name: (np.array(p_f, dtype=float), np.array(p_t, dtype=float))
            for name, (p_f, p_t) in self.ligament_insertions
        }


# --- frames and flexion -----------------------------------------------------------------------


def flexion_rotation(theta_rad: float) -> np.ndarray:
    """R_KC: orientation of the femur's knee_center frame C in the tibia's knee frame K.

    A right-handed rotation by ``theta_rad`` about FLEXION_AXIS_IN_KNEE_FRAME (Rodrigues), so
    positive flexion moves the femoral shaft (+z of C) posterior (-x of K).
    """
    u = np.asarray(FLEXION_AXIS_IN_KNEE_FRAME, dtype=float)
    u_hat = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    s, c = math.sin(theta_rad), math.cos(theta_rad)
    return np.eye(3) + s * u_hat + (1.0 - c) * (u_hat @ u_hat)


def _homogeneous(R: np.ndarray, p) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def knee_center_in_femur(params: KneeParams | None = None) -> np.ndarray:
    """X_FC (4x4): the knee_center (and tcp) frame in the femur body frame.

    Translation (0, 0, L) and a half turn about x: C's x = F's x (anterior), C's y = -F's y
    (medial), C's z = -F's z (proximal, towards the robot).
    """
    p = params or KneeParams()
    return _homogeneous(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, p.femur.knee_center_distance])


def femur_pose_in_tibia(theta_rad: float = 0.0, params: KneeParams | None = None) -> np.ndarray:
    """X_KF (4x4): femur body pose in the tibia frame at a flexion angle, knee centres matched.

    The femur's knee_center sits on K's origin rotated by ``flexion_rotation(theta_rad)``: the
    reference pose at 0 deg. A station or test places the femur with it (compression and the
    controller's corrections come on top).
    """
    X_FC = knee_center_in_femur(params)
    X_KC = _homogeneous(flexion_rotation(theta_rad), np.zeros(3))
    return X_KC @ np.linalg.inv(X_FC)


# --- condyles: closed-form contact ------------------------------------------------------------


def condyle_centers(params: KneeParams | None = None) -> dict[str, np.ndarray]:
    """'medial'/'lateral' condyle centre in the femur's knee_center frame [m]."""
    f = (params or KneeParams()).femur
    return {
        "medial": np.array([f.condyle_center_x, f.condyle_half_spacing, f.condyle_center_z]),
        "lateral": np.array([f.condyle_center_x, -f.condyle_half_spacing, f.condyle_center_z]),
    }


def _down_in_condyle(theta_rad: float) -> np.ndarray:
    """K's -z (the plateau's inward normal direction) expressed in the femur's condyle axes."""
    return flexion_rotation(theta_rad).T @ np.array([0.0, 0.0, -1.0])


def condyle_support_height(theta_rad: float, params: KneeParams | None = None) -> float:
    """Distal extent h [m] of a condyle below its centre at a flexion angle (exact ellipsoid).

    h = |S R^T z| = sqrt(a^2 sin^2 theta + c^2 cos^2 theta) for flexion about the y axis.
    """
    S = np.diag((params or KneeParams()).femur.condyle_semi_axes)
    return float(np.linalg.norm(S @ _down_in_condyle(theta_rad)))


def condyle_lowest_points(
    theta_rad: float, params: KneeParams | None = None
) -> dict[str, np.ndarray]:
    """Lowest point [m] of each exact condyle in K at a flexion angle (reference pose).

    On an ellipsoid the point extreme along n is S^2 n / |S n| from the centre.
    """
    p = params or KneeParams()
    S = np.diag(p.femur.condyle_semi_axes)
    n = _down_in_condyle(theta_rad)
    tip_C = S @ S @ n / np.linalg.norm(S @ n)
    R = flexion_rotation(theta_rad)
    return {side: R @ (centre + tip_C) for side, centre in condyle_centers(p).items()}


def condyle_force(depth, theta_rad: float, modulus: float, params: KneeParams | None = None):
    """Normal force [N] of one compliant condyle cut by a rigid plane ``depth`` deep.

    Exact for Drake's ellipsoid pressure field (module docstring): the plane normal is K's z
    and the condyle is flexed by ``theta_rad``; 0 for depth <= 0.
    """
    p = params or KneeParams()
    a, b, c = p.femur.condyle_semi_axes
    h = condyle_support_height(theta_rad, p)
    d = np.clip(np.asarray(depth, dtype=float), 0.0, h)
    return math.pi * modulus * a * b * c * d * d * (1.0 - 2.0 * d / (3.0 * h)) / h**3


def _modulus(params: KneeParams, modulus: float | None) -> float:
    return params.femur.hydroelastic_modulus if modulus is None else modulus


def knee_compression_force(
    depth, theta_rad: float = 0.0, params: KneeParams | None = None, modulus=None
):
    """Total force [N] of both condyles, each ``depth`` into a plane (the design model)."""
    p = params or KneeParams()
    return 2.0 * condyle_force(depth, theta_rad, _modulus(p, modulus), p)


def knee_compression_depth(
    force: float, theta_rad: float = 0.0, params: KneeParams | None = None, modulus=None
) -> float:
    """Depth [m] at which both condyles together carry ``force`` (closed form)."""
    p = params or KneeParams()
    e = _modulus(p, modulus)
    h = condyle_support_height(theta_rad, p)
    return _invert_monotonic(lambda d: knee_compression_force(d, theta_rad, p, e), force, h)


def knee_compression_stiffness(
    force: float, theta_rad: float = 0.0, params: KneeParams | None = None, modulus=None
) -> float:
    """dF/ddepth [N/m] of both condyles at total force ``force`` (closed form)."""
    p = params or KneeParams()
    e = _modulus(p, modulus)
    d = knee_compression_depth(force, theta_rad, p, e)
    step = 1e-9  # Central difference step [m], far below the ~0.2 mm depth.
    f_hi = knee_compression_force(d + step, theta_rad, p, e)
    f_lo = knee_compression_force(d - step, theta_rad, p, e)
    return float((f_hi - f_lo) / (2.0 * step))


def modulus_for_knee_stiffness(
    stiffness: float = PAPER_STIFFNESS_N_PER_M,
    force: float = NOMINAL_LOAD_N,
    params: KneeParams | None = None,
    theta_rad: float = 0.0,
) -> float:
    """Hydroelastic modulus [Pa] giving ``stiffness`` dF/ddepth at total ``force``.

    At fixed force the stiffness grows monotonically with the modulus (k ~ 2 sqrt(K F) with
    F = K delta^2, K ~ E), so a bisection on log E converges.
    """
    p = params or KneeParams()
    lo, hi = math.log(1e4), math.log(1e12)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if knee_compression_stiffness(force, theta_rad, p, math.exp(mid)) < stiffness:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


# --- tibial plateau ---------------------------------------------------------------------------


def plateau_contact_level(params: KneeParams | None = None) -> float:
    """Height [m] of the plateau at both compartment centres in K.

    The condyles' distal extent at 0 deg (centre z - c) plus the nominal compression.
    """
    p = params or KneeParams()
    return p.femur.condyle_center_z - p.femur.condyle_semi_axes[2] + p.tibia.nominal_compression


def _gauss(u: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * u * u)


def knee_plateau_height(x, y, params: KneeParams | None = None) -> np.ndarray:
    """True plateau surface height z(x, y) [m] in K (vectorized, broadcasts).

    Exactly ``plateau_contact_level`` at both compartment centres (the blend, eminence and
    edge terms have compact support away from them).
    """
    p = params or KneeParams()
    t = p.tibia
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    u = (x - t.compartment_center_x) / t.dish_sigma_x
    medial = t.medial_dish_depth * (
        1.0 - _gauss(u) * _gauss((y - t.medial_center_y) / t.dish_sigma_y)
    )
    lateral = t.lateral_dish_depth * (
        1.0 - _gauss(u) * _gauss((y - t.lateral_center_y) / t.dish_sigma_y)
    )
    mid_y = 0.5 * (t.medial_center_y + t.lateral_center_y)
    hb = t.compartment_blend_half_width
    w_medial = _smoothstep5((y - mid_y + hb) / (2.0 * hb))
    compartments = w_medial * medial + (1.0 - w_medial) * lateral
    # 1 - smoothstep(|y| / w) is C2 at the midline (its expansion starts with |y|^3).
    eminence = (
        t.eminence_height
        * (1.0 - _smoothstep5(np.abs(y - mid_y) / t.eminence_half_width))
        * _gauss((x - t.eminence_center_x) / t.eminence_sigma_x)
    )
    rw = t.edge_roll_width
    sx = _smoothstep5((np.abs(x) - (0.5 * t.length_x - rw)) / rw)
    sy = _smoothstep5((np.abs(y) - (0.5 * t.width_y - rw)) / rw)
    # 1 - (1 - sx)(1 - sy) is smooth across the corner diagonals (a max() would crease).
    roll = t.edge_drop * (1.0 - (1.0 - sx) * (1.0 - sy))
    return plateau_contact_level(p) + compartments + eminence - roll


def knee_plateau_grid(params: KneeParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Grid coordinates (xs, ys) [m] of the plateau mesh's top vertices."""
    t = (params or KneeParams()).tibia
    nx = round(t.length_x / t.grid_step) + 1
    ny = round(t.width_y / t.grid_step) + 1
    xs = np.linspace(-0.5 * t.length_x, 0.5 * t.length_x, nx)
    ys = np.linspace(-0.5 * t.width_y, 0.5 * t.width_y, ny)
    return xs, ys


def knee_plateau_mesh(params: KneeParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Closed, outward-oriented triangle mesh of the plateau slab: (vertices, faces) in K.

    The heightfield top on the grid, vertical sides down to a flat bottom
    ``plateau_thickness`` below the contact level (ns_drake.geometry.heightfield_mesh).
    """
    p = params or KneeParams()
    xs, ys = knee_plateau_grid(p)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    z_bottom = plateau_contact_level(p) - p.tibia.plateau_thickness
    return heightfield_mesh(xs, ys, knee_plateau_height(X, Y, p), z_bottom)


# --- ligaments --------------------------------------------------------------------------------


def ligament_lengths(theta_rad: float, params: KneeParams | None = None) -> dict[str, float]:
    """Straight-line length [m] of each ligament at a flexion angle (reference pose).

    The femur's knee_center is on K's origin, rotated by ``flexion_rotation(theta_rad)``.
    """
    R = flexion_rotation(theta_rad)
    return {
        name: float(np.linalg.norm(p_t - R @ p_f))
        for name, (p_f, p_t) in (params or KneeParams()).insertions.items()
    }


def ligament_reference_lengths(params: KneeParams | None = None) -> dict[str, float]:
    """Length [m] of each ligament at 0 deg flexion, where knee_center coincides with K."""
    return ligament_lengths(0.0, params)


# --- mass properties --------------------------------------------------------------------------


def _cylinder_z(radius: float, length: float, centre) -> tuple[float, np.ndarray, np.ndarray]:
    """(volume, centre, inertia per unit mass about the centre) of a z-aligned cylinder."""
    i_t = (3.0 * radius**2 + length**2) / 12.0
    return (
        math.pi * radius**2 * length,
        np.asarray(centre, float),
        np.diag([i_t, i_t, 0.5 * radius**2]),
    )


def _ellipsoid(semi_axes, centre) -> tuple[float, np.ndarray, np.ndarray]:
    a, b, c = semi_axes
    unit = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 5.0
    return 4.0 / 3.0 * math.pi * a * b * c, np.asarray(centre, float), unit


def _box(size, centre) -> tuple[float, np.ndarray, np.ndarray]:
    lx, ly, lz = size
    unit = np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2]) / 12.0
    return lx * ly * lz, np.asarray(centre, float), unit


def _composite(parts, mass: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of primitives of equal density and total ``mass``."""
    volume = sum(v for v, _, _ in parts)
    masses = [mass * v / volume for v, _, _ in parts]
    com = sum(m * ctr for m, (_, ctr, _) in zip(masses, parts, strict=True)) / mass
    inertia = np.zeros((3, 3))
    for m, (_, ctr, unit) in zip(masses, parts, strict=True):
        r = ctr - com
        inertia += m * unit + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


def _femur_layout(p: KneeParams) -> dict[str, tuple[float, float]]:
    """Body-frame z extent (start, end) [m] of the femur's mount and shaft visuals."""
    f = p.femur
    shaft_end = f.knee_center_distance - f.metaphysis_center_height
    return {"mount": (0.0, f.mount_thickness), "shaft": (f.mount_thickness, shaft_end)}


def _knee_to_body(p: KneeParams, point_C) -> np.ndarray:
    """A point given in the femur's knee_center frame, in the femur body frame."""
    X_FC = knee_center_in_femur(p)
    return X_FC[:3, :3] @ np.asarray(point_C, float) + X_FC[:3, 3]


def femur_mass_properties(params: KneeParams | None = None):
    """Mass, COM (femur body frame) and inertia about the COM of the femur replica.

    Uniform density over mount disc, shaft, metaphysis and condyles, scaled to the mass.
    Returns (mass, p_FoFcm (3,), I_Fcm_F (3, 3)).
    """
    p = params or KneeParams()
    f = p.femur
    parts = [
        _cylinder_z(radius, z1 - z0, [0.0, 0.0, 0.5 * (z0 + z1)])
        for radius, (z0, z1) in zip(
            (f.mount_radius, f.shaft_radius), _femur_layout(p).values(), strict=True
        )
    ]
    # The ellipsoids are axis-aligned in both frames (the half turn about x only flips signs).
    parts.append(
        _ellipsoid(f.metaphysis_semi_axes, _knee_to_body(p, [0, 0, f.metaphysis_center_height]))
    )
    for centre in condyle_centers(p).values():
        parts.append(_ellipsoid(f.condyle_semi_axes, _knee_to_body(p, centre)))
    return _composite(parts, f.mass)


def _tibia_layout(p: KneeParams) -> dict[str, tuple[float, float]]:
    """K-frame z extent (bottom, top) [m] of the plateau slab and the shaft."""
    slab_bottom = plateau_contact_level(p) - p.tibia.plateau_thickness
    return {
        "slab": (slab_bottom, plateau_contact_level(p)),
        "shaft": (slab_bottom - p.tibia.shaft_length, slab_bottom),
    }


def tibia_mass_properties(params: KneeParams | None = None):
    """Mass, COM and inertia about the COM (tibia frame): slab box + shaft, uniform density."""
    p = params or KneeParams()
    t = p.tibia
    (s0, s1), (h0, h1) = _tibia_layout(p).values()
    parts = [
        _box((t.length_x, t.width_y, s1 - s0), [0.0, 0.0, 0.5 * (s0 + s1)]),
        _cylinder_z(t.shaft_radius, h1 - h0, [0.0, 0.0, 0.5 * (h0 + h1)]),
    ]
    return _composite(parts, t.mass)


# --- SDFormat ---------------------------------------------------------------------------------


def _cylinder_visual(ind: str, name: str, radius: float, z0: float, z1: float, rgba) -> str:
    return (
        f'{ind}<visual name="{name}">\n'
        f"{ind}  <pose>0 0 {_fmt(0.5 * (z0 + z1))} 0 0 0</pose>\n"
        f"{ind}  <geometry><cylinder><radius>{_fmt(radius)}</radius>"
        f"<length>{_fmt(z1 - z0)}</length></cylinder></geometry>\n"
        f"{_material(ind + '  ', rgba)}"
        f"{ind}</visual>\n"
    )


def _ellipsoid_geometry(semi_axes) -> str:
    return f"<geometry><ellipsoid><radii>{_vec(semi_axes)}</radii></ellipsoid></geometry>"


def femur_sdf(params: KneeParams | None = None) -> str:
    """SDFormat text of the femur replica (one body, primitives only, no external files)."""
    p = params or KneeParams()
    f = p.femur
    mass, com, inertia = femur_mass_properties(p)
    ind = "      "
    body = f.body_name
    out = [
        _SDF_HEADER,
        "  <!-- Generated by scripts/make_knee_models.py from\n"
        "       ns_drake.knee_geometry.KneeFemurParams; do not edit. -->\n",
        f'  <model name="{f.model_name}">\n',
        f'    <link name="{body}">\n',
        "      <!-- Frame origin: mounting face on the robot flange; +z along the femoral\n"
        "           shaft away from the robot, towards the knee; x anterior, y lateral\n"
        "           (right knee). Uniform density; COM at\n"
        f"           ({_vec(com)}) m. -->\n",
        _inertial(ind, mass, com, inertia),
    ]
    layout = _femur_layout(p)
    out.append(_cylinder_visual(ind, "mount_visual", f.mount_radius, *layout["mount"], f.rgba))
    out.append(_cylinder_visual(ind, "shaft_visual", f.shaft_radius, *layout["shaft"], f.rgba))
    meta = _knee_to_body(p, [0.0, 0.0, f.metaphysis_center_height])
    out += [
        f'{ind}<visual name="metaphysis_visual">\n',
        f"{ind}  <pose>{_vec(meta)} 0 0 0</pose>\n",
        f"{ind}  {_ellipsoid_geometry(f.metaphysis_semi_axes)}\n",
        _material(ind + "  ", f.rgba),
        f"{ind}</visual>\n",
    ]
    # The condyles are axis-aligned ellipsoids, symmetric under the half turn between the
    # body and knee frames, so their poses need no rotation.
    for side, centre_C in condyle_centers(p).items():
        pose = f"<pose>{_vec(_knee_to_body(p, centre_C))} 0 0 0</pose>"
        geometry = _ellipsoid_geometry(f.condyle_semi_axes)
        out += [
            f'{ind}<visual name="{side}_condyle_visual">\n',
            f"{ind}  {pose}\n",
            f"{ind}  {geometry}\n",
            _material(ind + "  ", f.rgba),
            f"{ind}</visual>\n",
            f'{ind}<collision name="{side}_condyle">\n',
            f"{ind}  {pose}\n",
            f"{ind}  {geometry}\n",
            _proximity_block(
                ind + "  ",
                compliant=True,
                modulus=f.hydroelastic_modulus,
                resolution_hint=f.mesh_resolution_hint,
                hunt_crossley=f.hunt_crossley_dissipation,
                relaxation_time=f.relaxation_time,
                mu_dynamic=f.mu_dynamic,
                mu_static=f.mu_static,
            ),
            f"{ind}</collision>\n",
        ]
    out += [
        "    </link>\n",
        "    <!-- Knee centre: on the flexion axis midway between the condyles; axes\n"
        "         anatomical (x anterior, y medial, z proximal), a half turn about x from the\n"
        "         body frame. Coincides with the tibia's body frame at 0 deg flexion. -->\n",
        f'    <frame name="knee_center" attached_to="{body}">\n',
        f'      <pose degrees="true">0 0 {_fmt(f.knee_center_distance)} 180 0 0</pose>\n',
        "    </frame>\n",
        "    <!-- The controller's tool frame: identical to knee_center. -->\n",
        '    <frame name="tcp" attached_to="knee_center">\n',
        "      <pose>0 0 0 0 0 0</pose>\n",
        "    </frame>\n",
        "  </model>\n",
        "</sdf>\n",
    ]
    return "".join(out)


def tibia_sdf(params: KneeParams | None = None) -> str:
    """SDFormat text of the tibia; the plateau mesh is referenced through the models package."""
    p = params or KneeParams()
    t = p.tibia
    mass, com, inertia = tibia_mass_properties(p)
    uri = f"package://{PACKAGE_NAME}/{PACKAGE_SUBDIR}/{t.mesh_file}"
    geometry = f"<geometry><mesh><uri>{uri}</uri></mesh></geometry>"
    ind = "      "
    shaft_z0, shaft_z1 = _tibia_layout(p)["shaft"]
    return "".join(
        [
            _SDF_HEADER,
            "  <!-- Generated by scripts/make_knee_models.py from\n"
            "       ns_drake.knee_geometry.KneeTibiaParams; do not edit. -->\n",
            f'  <model name="{t.model_name}">\n',
            f'    <link name="{t.body_name}">\n',
            "      <!-- Body frame = knee frame: origin on the flexion axis midway between the\n"
            "           condyles at 0 deg flexion; x anterior, y medial, z proximal (right\n"
            "           knee). The plateau lies below the origin. Weld this body to the world.\n"
            "      -->\n",
            _inertial(ind, mass, com, inertia),
            f'{ind}<visual name="plateau_visual">\n',
            f"{ind}  {geometry}\n",
            _material(ind + "  ", t.rgba),
            f"{ind}</visual>\n",
            f'{ind}<collision name="plateau">\n',
            f"{ind}  {geometry}\n",
            _proximity_block(
                ind + "  ",
                compliant=False,
                relaxation_time=t.relaxation_time,
                mu_dynamic=t.mu_dynamic,
                mu_static=t.mu_static,
            ),
            f"{ind}</collision>\n",
            _cylinder_visual(ind, "shaft_visual", t.shaft_radius, shaft_z0, shaft_z1, t.rgba),
            "    </link>\n",
            "  </model>\n",
            "</sdf>\n",
        ]
    )

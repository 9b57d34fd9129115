"""Geometry of the knee experiment: an original-size right-knee replica (femur and tibia).

The paper's multi-force experiment (Wilhelm et al. 2019, "Multi-force control with position
prioritization", Fig. 5) flexes an additive-manufactured, ORIGINAL-SIZE human knee replica:
the femur is rigidly attached to the robot's tip, the tibia is fixed, and ropes mimic the
cruciate and collateral ligaments. The paper gives no dimensions, so this module defines the
replica from a few documented anatomical parameters (pure numpy, no Drake);
``scripts/make_models.py`` renders it to ``models/knee/`` (``scripts/modelgen/knee.py``) and
``ns_drake.geometry.knee_condyles`` gives the condyles' contact in closed form:

- ``KneeFemurParams`` / ``condyle_centers``: a mounting disc, a visual shaft and metaphysis,
  and two compliant-hydroelastic ellipsoidal condyles (the only collision geometry of the
  femur).
- ``KneeTibiaParams`` / ``plateau_contact_level`` / ``knee_plateau_height``: a rigid tibial
  plateau (concave medial dish, flatter lateral compartment, intercondylar eminence,
  rolled-down edges) and a visual tibial shaft.
- ``LIGAMENT_INSERTIONS`` / ``ligament_lengths`` / ``ligament_reference_lengths``: ACL, PCL,
  MCL and LCL insertion points at approximate anatomical positions.
- ``flexion_rotation`` / ``FLEXION_AXIS_IN_KNEE_FRAME`` / ``femur_pose_in_tibia`` /
  ``knee_center_in_femur``: the flexion convention that the station, the controller and the
  tests share.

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ns_drake.geometry.common import edge_rise, gauss, smoothstep5

__all__ = [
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
    "condyle_centers",
    "plateau_contact_level",
    "knee_plateau_height",
    "ligament_lengths",
    "ligament_reference_lengths",
]

Vec3 = tuple[float, float, float]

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


# --- condyles --------------------------------------------------------------------------------


def condyle_centers(params: KneeParams | None = None) -> dict[str, np.ndarray]:
    """'medial'/'lateral' condyle centre in the femur's knee_center frame [m]."""
    f = (params or KneeParams()).femur
    return {
        "medial": np.array([f.condyle_center_x, f.condyle_half_spacing, f.condyle_center_z]),
        "lateral": np.array([f.condyle_center_x, -f.condyle_half_spacing, f.condyle_center_z]),
    }


# --- tibial plateau ---------------------------------------------------------------------------


def plateau_contact_level(params: KneeParams | None = None) -> float:
    """Height [m] of the plateau at both compartment centres in K.

    The condyles' distal extent at 0 deg (centre z - c) plus the nominal compression.
    """
    p = params or KneeParams()
    return p.femur.condyle_center_z - p.femur.condyle_semi_axes[2] + p.tibia.nominal_compression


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
        1.0 - gauss(u) * gauss((y - t.medial_center_y) / t.dish_sigma_y)
    )
    lateral = t.lateral_dish_depth * (
        1.0 - gauss(u) * gauss((y - t.lateral_center_y) / t.dish_sigma_y)
    )
    mid_y = 0.5 * (t.medial_center_y + t.lateral_center_y)
    hb = t.compartment_blend_half_width
    w_medial = smoothstep5((y - mid_y + hb) / (2.0 * hb))
    compartments = w_medial * medial + (1.0 - w_medial) * lateral
    # 1 - smoothstep(|y| / w) is C2 at the midline (its expansion starts with |y|^3).
    eminence = (
        t.eminence_height
        * (1.0 - smoothstep5(np.abs(y - mid_y) / t.eminence_half_width))
        * gauss((x - t.eminence_center_x) / t.eminence_sigma_x)
    )
    roll = t.edge_drop * edge_rise(x, y, t.length_x, t.width_y, t.edge_roll_width)
    return plateau_contact_level(p) + compartments + eminence - roll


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

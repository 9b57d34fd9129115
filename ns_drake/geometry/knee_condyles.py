"""The knee femur's condyles in closed form: distal extent, lowest points, compression.

Contact. The condyle centres lie on the flexion axis (``ns_drake.geometry.knee``), so flexing
slides/rolls each condyle on the plateau; their sagittal profile is slightly elliptical
(anterior-posterior semi-axis a larger than the proximal-distal one c), so the distal extent
grows with flexion as h(theta) = sqrt(a^2 sin^2 theta + c^2 cos^2 theta) (+0.13 mm at
11.5 deg, +2.3 mm at 60 deg) and the contact point moves posterior (like femoral roll-back):
a non-linear coupling between the flexion task and the compression force that the controller
has to absorb.

Contact stiffness. Drake's pressure field in a compliant ellipsoid S = diag(a, b, c) is
p = E (1 - |S^-1 x|). Cut by a rigid plane at depth delta along a direction in which the
ellipsoid's support distance is h, it gives (affine map of the sphere result)

    F(delta) = pi E a b c delta^2 (1 - 2 delta / (3 h)) / h^3,

i.e. F ~ pi E delta^2 per condyle for a sphere, (a b / c^2) pi E delta^2 at 0 deg flexion;
with both condyles loaded, k = dF/ddelta ~ 2 F / delta. The default modulus makes the closed
form give the paper's c = 250 kN/m at 20 N total (``modulus_for_knee_stiffness``); the
values measured in Drake are listed at ``KneeFemurParams.hydroelastic_modulus``. Pure numpy,
used by the tests (start poses, design rule) and by anyone who needs the replica's c.
"""

from __future__ import annotations

import math

import numpy as np

from ns_drake.geometry.common import central_slope, invert_increasing, log_bisect_increasing
from ns_drake.geometry.knee import (
    NOMINAL_LOAD_N,
    PAPER_STIFFNESS_N_PER_M,
    KneeParams,
    condyle_centers,
    flexion_rotation,
)

__all__ = [
    "condyle_support_height",
    "condyle_lowest_points",
    "condyle_force",
    "knee_compression_force",
    "knee_compression_depth",
    "knee_compression_stiffness",
    "modulus_for_knee_stiffness",
]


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
    return invert_increasing(lambda d: knee_compression_force(d, theta_rad, p, e), force, h)


def knee_compression_stiffness(
    force: float, theta_rad: float = 0.0, params: KneeParams | None = None, modulus=None
) -> float:
    """dF/ddepth [N/m] of both condyles at total force ``force`` (closed form)."""
    p = params or KneeParams()
    e = _modulus(p, modulus)
    d = knee_compression_depth(force, theta_rad, p, e)
    # Central difference step [m], far below the ~0.2 mm depth.
    return central_slope(lambda x: knee_compression_force(x, theta_rad, p, e), d, 1e-9)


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
    return log_bisect_increasing(
        lambda e: knee_compression_stiffness(force, theta_rad, p, e), stiffness, 1e4, 1e12
    )

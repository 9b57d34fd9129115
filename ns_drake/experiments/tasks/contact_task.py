"""The contact task of Table 1: the logo on the plateau and its 10-50 N force profile.

The paper traces a logo with two position-controlled translations, "via pentic splines,
pausing at the logo's corners, with a referenced velocity maximum" of 20 mm/s (10 mm/s in
the slower repetition), while the normal force is modulated "continuously ... in the range
from 10 to 50 N" along the edges, in the null space of the position task.
"""

from __future__ import annotations

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.experiments.tasks.quintic import quintic_polynomial
from ns_drake.experiments.tasks.trajectories import (
    TaskTrajectories,
    bisect_time,
    quintic_path,
    segment_endpoints,
)

# Relative tolerance that tells a moving segment from a pause when reading a path back.
_MOVE_TOL = 1e-12

# The logo: "TUM" (the authors' university) as one closed polyline, letters drawn in blocky
# strokes and joined into a single stroke, underlined to close the loop. Coordinates are in the
# plateau plane, x anterior (reading direction), y medial-lateral, metres, centred at the
# origin (bounding box [-0.09, 0.09] x [-0.045, 0.045]).
#
#     +---+-------+     +   +
#         |       |     |\ /|          T: stem up, bar to the left, then the bar back to
#         |       |     | + |             the right up to the U (a 180 deg turn at the bar's
#         |       +-----+   |             left end; the bar is traced twice over 30 mm)
#         |                 |          U: down, across, up; its right stroke is M's left one
#         +-----------------+          M: V-notch down to the middle and up, right stroke down
#                                      underline back to the T stem (15 mm below the U)
#
# 10 corners, 10 segments (shortest 30 mm), length 0.736 m.
LOGO_WAYPOINTS_M: np.ndarray = np.array(
    [
        [-0.0600, -0.0450],  # underline left end = T stem foot (start and end)
        [-0.0600, 0.0450],  # T stem top
        [-0.0900, 0.0450],  # T bar left end
        [-0.0250, 0.0450],  # T bar right end = U top left
        [-0.0250, -0.0300],  # U bottom left
        [0.0250, -0.0300],  # U bottom right
        [0.0250, 0.0450],  # U top right = M top left
        [0.0575, 0.0000],  # M notch
        [0.0900, 0.0450],  # M top right
        [0.0900, -0.0450],  # M foot = underline right end
        [-0.0600, -0.0450],  # back to the start (closed)
    ]
)
LOGO_WAYPOINTS_M.setflags(write=False)


# The swing shape of the force profile: g(u) = 64 u^3 (1 - u)^3 on u in [0, 1], with g(0) =
# g(1) = 0, g(1/2) = 1, 0 <= g <= 1, and g', g'' zero at both ends (so swings join C2).
# Expanded: 64 (u^3 - 3 u^4 + 3 u^5 - u^6).
_SWING = np.array([0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0])


def _swing_polynomial(f_low: float, f_high: float, D: float) -> Polynomial:
    """f_low + (f_high - f_low) g(t / D) in local time t."""
    c = _SWING * (f_high - f_low) / D ** np.arange(len(_SWING))
    c[0] += f_low
    return Polynomial(c)


def logo_force_profile(
    path_traj: PiecewisePolynomial,
    f_min: float = 10.0,
    f_max: float = 50.0,
    wavelength_m: float = 0.05,
    f_contact: float = 10.0,
    t_contact: float = 0.0,
) -> PiecewisePolynomial:
    """Normal compression force f_d(t) for the logo, modulated along the edges (1x1, N).

    The paper applies "continuously varying compression forces in the range from 10 to 50 N"
    modulated "along the edges". Shape, built exactly (no fitting):

    * lead-in, ``[t_contact, path start]``: a quintic ramp from ``f_contact`` to ``f_min``, so
      contact is established and settled before the tool moves (constant if they are equal);
    * pauses (corners, start, end): ``f_min``, constant;
    * each edge of length L carries ``n = max(1, round(L / wavelength_m))`` swings
      ``f_min -> f_max -> f_min``. The edge is cut at the times where the tool has covered
      L/n, 2L/n, ... of it, so every swing spans the same distance along the edge and the
      spatial pattern is the same at every speed; inside a swing of duration D the force is
      ``f_min + (f_max - f_min) g(u)``, ``g(u) = 64 u^3 (1 - u)^3``, ``u`` the normalized time
      of the swing, peaking at ``f_max`` halfway through the swing.

    f_d stays inside [f_min, f_max] exactly and is C2 (every swing starts and ends with zero
    rate and acceleration), so f_dot_d is a continuous feedforward. After the path ends the
    value clamps to ``f_min``.

    Args:
        path_traj: a path from ``quintic_path`` (straight moving segments and constant pauses).
        f_min, f_max: force range, 0 <= f_min < f_max.
        wavelength_m: target distance along an edge per swing.
        f_contact: force at ``t_contact`` (start of the lead-in ramp), >= 0.
        t_contact: start of the lead-in; must be before the path's start if a ramp is needed.
    """
    if not 0.0 <= f_min < f_max:
        raise ValueError(f"need 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    if not wavelength_m > 0.0:
        raise ValueError(f"wavelength_m must be positive, got {wavelength_m}")
    if not f_contact >= 0.0:
        raise ValueError(f"f_contact must be >= 0, got {f_contact}")
    breaks, values, chords = segment_endpoints(path_traj)
    scale = max(1.0, float(np.max(np.abs(values))))

    polys: list[Polynomial] = []
    times: list[float] = []
    t0 = float(breaks[0])
    if t0 > t_contact:
        times.append(float(t_contact))
        polys.append(quintic_polynomial(f_contact, f_min, t0 - t_contact))
    elif f_contact != f_min:
        raise ValueError(
            f"a lead-in ramp from f_contact={f_contact} to f_min={f_min} needs the path to "
            f"start after t_contact={t_contact}, but it starts at {t0}"
        )
    for k, L in enumerate(chords):
        a, b = float(breaks[k]), float(breaks[k + 1])
        if L <= _MOVE_TOL * scale:
            times.append(a)
            polys.append(Polynomial(float(f_min)))
            continue
        n = max(1, round(L / wavelength_m))

        def covered(t: float, k: int = k) -> float:
            return float(np.linalg.norm(path_traj.value(t).ravel() - values[k]))

        cuts = [a] + [bisect_time(covered, j * L / n, a, b) for j in range(1, n)] + [b]
        for c0, c1 in zip(cuts[:-1], cuts[1:], strict=True):
            times.append(c0)
            polys.append(_swing_polynomial(f_min, f_max, c1 - c0))
    times.append(float(breaks[-1]))
    return PiecewisePolynomial(polys, times)


def make_contact_task(
    speed_mm_s: float = 20.0,
    pause_s: float = 0.5,
    t_start: float = 2.0,
    settle_s: float = 1.0,
    f_min: float = 10.0,
    f_max: float = 50.0,
    f_contact: float = 10.0,
    wavelength_m: float = 0.05,
    waypoints: np.ndarray | None = None,
) -> TaskTrajectories:
    """The contact task of Table 1: the logo at ``speed_mm_s`` with the 10-50 N force profile.

    The force lead-in runs over ``[0, t_start]`` (contact first), the path starts at
    ``t_start`` (with a pause), and the simulation runs ``settle_s`` past the path's end.
    The measured window is the path's time range. The paper does not give the corner pause;
    0.5 s is our choice.
    """
    if not speed_mm_s > 0.0:
        raise ValueError(f"speed_mm_s must be positive, got {speed_mm_s}")
    w = LOGO_WAYPOINTS_M if waypoints is None else waypoints
    path = quintic_path(w, speed_mm_s * 1e-3, pause_s, t_start)
    force = logo_force_profile(
        path, f_min=f_min, f_max=f_max, wavelength_m=wavelength_m, f_contact=f_contact
    )
    return TaskTrajectories.over_position("contact", path, force, settle_s)

"""Task trajectories of the paper's two experiments as Drake ``PiecewisePolynomial``s.

What: the reference signals that the controllers track (Wilhelm et al. 2019, section
"Experiments"):

* contact task (Table 1): a logo traced with two position-controlled translations on the
  tibia plateau, built from quintic ("pentic") rest-to-rest splines that pause at every
  corner with a referenced maximum velocity of 20 mm/s (10 mm/s in the slower repetition),
  while the normal compression force is modulated continuously between 10 and 50 N along the
  edges (in the null space of the position task);
* knee flexion (Tables 2-3): a 1-D flexion rotation 0 -> 11.5 deg -> 0 with a maximum rate of
  2.75 deg/s, and a 3-D force target whose components vary between 10 and 30 N.

Why ``PiecewisePolynomial``: a ``TrajectorySource`` serves the value and, through
``.derivative()``, the exact feedforward rates (x_dot_d, f_dot_d) that the velocity-level
control laws use (eq. 5 and eq. 19). Every trajectory here is built exactly from per-segment
``pydrake.polynomial.Polynomial``s (no fitting), so bounds such as "peak speed equals v_max"
or "force stays in [f_min, f_max]" hold to round-off, and every trajectory is C2 (value, rate
and acceleration continuous), so the feedforward has no jumps.

Drake conventions relied on (checked against drake 1.51.1): each segment polynomial is in the
local time ``t - start_time(segment)``, and ``value(t)`` clamps ``t`` to
``[start_time(), end_time()]``, so every trajectory here ends with a constant segment whose
derivatives are zero: evaluating it after its end gives a resting reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

__all__ = [
    "LOGO_WAYPOINTS_M",
    "QUINTIC_PEAK_RATE",
    "TaskTrajectories",
    "polyline_length",
    "quintic_path",
    "path_arclength",
    "logo_force_profile",
    "flexion_trajectory",
    "knee_force_profile",
    "make_contact_task",
    "make_knee_task",
]

# Peak of ds/dtau for s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: s' = 30 tau^2 (1 - tau)^2 is
# largest at tau = 1/2, where it is 30/16. A segment of length L and duration T therefore
# peaks at 1.875 L / T, which fixes T = 1.875 L / v_max.
QUINTIC_PEAK_RATE = 1.875

# Relative tolerance used to tell a moving segment from a pause when reading a trajectory back.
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


@dataclass(frozen=True)
class TaskTrajectories:
    """The references of one experiment, ready for ``TrajectorySource``.

    Attributes:
        name: ``"contact"`` or ``"knee"``.
        position: position task x_d(t): the logo in plateau-plane coordinates (2x1, m) or the
            flexion angle (1x1, rad). ``position.derivative()`` is x_dot_d.
        force: force task f_d(t): the normal compression force (1x1, N, compression positive)
            or the 3-D force (3x1, N). ``force.derivative()`` is f_dot_d.
        duration_s: suggested simulation length (the task plus a settling tail).
        t_task_start_s, t_task_end_s: the window in which the paper's measures are taken (from
            the start of the position task to its end; the force lead-in is excluded).
    """

    name: str
    position: PiecewisePolynomial
    force: PiecewisePolynomial
    duration_s: float
    t_task_start_s: float
    t_task_end_s: float

    def velocity(self) -> PiecewisePolynomial:
        """x_dot_d(t), the position feedforward."""
        return self.position.derivative()

    def force_rate(self) -> PiecewisePolynomial:
        """f_dot_d(t), the force feedforward."""
        return self.force.derivative()


def polyline_length(waypoints: np.ndarray) -> float:
    """Total length of the polyline through ``waypoints`` (K, d)."""
    w = _as_waypoints(waypoints)
    return float(np.sum(np.linalg.norm(np.diff(w, axis=0), axis=1)))


def _as_waypoints(waypoints: np.ndarray) -> np.ndarray:
    w = np.asarray(waypoints, dtype=float)
    if w.ndim == 1:
        w = w[:, None]  # a sequence of scalars is a 1-D path (e.g. an angle)
    if w.ndim != 2 or w.shape[0] < 2:
        raise ValueError(f"waypoints must have shape (K, d) with K >= 2, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("waypoints must be finite")
    return w


def _constant_matrix(value: np.ndarray) -> np.ndarray:
    """A (d, 1) matrix of constant Polynomials."""
    return np.array([[Polynomial(float(v))] for v in value], dtype=object)


def _quintic_coefficients(start: float, delta: float, T: float) -> np.ndarray:
    """Coefficients (in local time t, ascending) of start + delta * s(t / T), s the smoothstep
    10 tau^3 - 15 tau^4 + 6 tau^5 (zero rate and acceleration at both ends)."""
    return np.array(
        [start, 0.0, 0.0, 10.0 * delta / T**3, -15.0 * delta / T**4, 6.0 * delta / T**5]
    )


def _quintic_matrix(start: np.ndarray, end: np.ndarray, T: float) -> np.ndarray:
    return np.array(
        [[Polynomial(_quintic_coefficients(a, b - a, T))] for a, b in zip(start, end, strict=True)],
        dtype=object,
    )


def quintic_path(
    waypoints: np.ndarray, v_max: float, pause_s: float, t_start: float = 0.0
) -> PiecewisePolynomial:
    """Straight rest-to-rest quintic segments through ``waypoints``, pausing at each one.

    The paper moves "via pentic splines, pausing at the logo's corners, with a referenced
    velocity maximum" (contact task). Segment i from w_i to w_{i+1} is
    ``w_i + (w_{i+1} - w_i) s(tau)``, ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``,
    ``tau = (t - t_i) / T_i``, with ``T_i = 1.875 |w_{i+1} - w_i| / v_max`` so that its peak
    speed (reached mid-segment) is exactly ``v_max``. Rate and acceleration vanish at both
    ends, so the path is C2 and stops at every corner.

    Timing: the trajectory starts at ``t_start`` with a pause (constant segment) of ``pause_s``
    at the first waypoint, and every later waypoint, the last one included, is followed by a
    pause of ``pause_s`` (none if ``pause_s == 0``). Before ``t_start`` Drake clamps the value
    to the first waypoint.

    Args:
        waypoints: (K, d) array (a (K,) array is read as d = 1), K >= 2, any dimension d;
            consecutive waypoints must differ.
        v_max: peak speed of every segment (Euclidean norm of the rate), units of waypoints/s.
        pause_s: rest at each waypoint, >= 0.
        t_start: time of the first break.

    Returns:
        A (d, 1) PiecewisePolynomial of degree 5.
    """
    w = _as_waypoints(waypoints)
    if not v_max > 0.0 or not math.isfinite(v_max):
        raise ValueError(f"v_max must be positive and finite, got {v_max}")
    if not pause_s >= 0.0 or not math.isfinite(pause_s):
        raise ValueError(f"pause_s must be >= 0 and finite, got {pause_s}")
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(lengths <= 0.0):
        i = int(np.argmin(lengths))
        raise ValueError(f"waypoints {i} and {i + 1} coincide; a segment needs a length")

    matrices: list[np.ndarray] = []
    breaks = [float(t_start)]

    def add(matrix: np.ndarray, duration: float) -> None:
        matrices.append(matrix)
        breaks.append(breaks[-1] + duration)

    if pause_s > 0.0:
        add(_constant_matrix(w[0]), pause_s)
    for i, L in enumerate(lengths):
        T = QUINTIC_PEAK_RATE * float(L) / v_max
        add(_quintic_matrix(w[i], w[i + 1], T), T)
        if pause_s > 0.0:
            add(_constant_matrix(w[i + 1]), pause_s)
    return PiecewisePolynomial(matrices, breaks)


def _segment_endpoints(traj: PiecewisePolynomial) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Breaks (S+1,), values at the breaks (S+1, d) and segment chord lengths (S,)."""
    breaks = np.asarray(traj.get_segment_times(), dtype=float)
    values = np.array([traj.value(b).ravel() for b in breaks])
    chords = np.linalg.norm(np.diff(values, axis=0), axis=1)
    return breaks, values, chords


def path_arclength(traj: PiecewisePolynomial, t: float | np.ndarray) -> float | np.ndarray:
    """Arc length travelled along a path from ``quintic_path`` at time(s) ``t``.

    Computed from the segment structure, not by integrating the speed: every segment of a
    ``quintic_path`` moves along a straight line without turning back (s(tau) is monotone),
    so the distance travelled inside segment k at time t is ``|x(t) - x(t_k)|`` and the arc
    length is the sum of the earlier segments' chords plus that. Exact to round-off for such
    paths; for other trajectories it is the length of the chords (a lower bound). ``t`` is
    clamped to the trajectory's time range.
    """
    breaks, values, chords = _segment_endpoints(traj)
    cumulative = np.concatenate([[0.0], np.cumsum(chords)])
    ts = np.clip(np.asarray(t, dtype=float), breaks[0], breaks[-1])
    flat = ts.ravel()
    k = np.clip(np.searchsorted(breaks, flat, side="right") - 1, 0, len(chords) - 1)
    x = traj.vector_values(flat).reshape(values.shape[1], flat.size)  # (d, n), one column a time
    out = cumulative[k] + np.linalg.norm(x.T - values[k], axis=1)
    if np.ndim(t) == 0:
        return float(out[0])
    return out.reshape(ts.shape)


# The swing shape of the force profile: g(u) = 64 u^3 (1 - u)^3 on u in [0, 1], with g(0) =
# g(1) = 0, g(1/2) = 1, 0 <= g <= 1, and g', g'' zero at both ends (so swings join C2).
# Expanded: 64 (u^3 - 3 u^4 + 3 u^5 - u^6).
_SWING = np.array([0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0])


def _swing_polynomial(f_low: float, f_high: float, D: float) -> Polynomial:
    """f_low + (f_high - f_low) g(t / D) in local time t."""
    c = _SWING * (f_high - f_low) / D ** np.arange(len(_SWING))
    c[0] += f_low
    return Polynomial(c)


def _ramp_polynomial(f0: float, f1: float, D: float) -> Polynomial:
    """Quintic rest-to-rest ramp from f0 to f1 over D in local time."""
    return Polynomial(_quintic_coefficients(f0, f1 - f0, D))


def _bisect_time(fun, target: float, lo: float, hi: float, iterations: int = 80) -> float:
    """Time in [lo, hi] where the increasing function ``fun`` reaches ``target``."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if fun(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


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
    breaks, values, chords = _segment_endpoints(path_traj)
    scale = max(1.0, float(np.max(np.abs(values))))

    polys: list[Polynomial] = []
    times: list[float] = []
    t0 = float(breaks[0])
    if t0 > t_contact:
        times.append(float(t_contact))
        polys.append(_ramp_polynomial(f_contact, f_min, t0 - t_contact))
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

        cuts = [a] + [_bisect_time(covered, j * L / n, a, b) for j in range(1, n)] + [b]
        for c0, c1 in zip(cuts[:-1], cuts[1:], strict=True):
            times.append(c0)
            polys.append(_swing_polynomial(f_min, f_max, c1 - c0))
    times.append(float(breaks[-1]))
    return PiecewisePolynomial(polys, times)


def flexion_trajectory(
    max_deg: float = 11.5,
    rate_deg_s: float = 2.75,
    pause_s: float = 1.0,
    cycles: int = 1,
    t_start: float = 1.0,
) -> PiecewisePolynomial:
    """Knee flexion angle 0 -> max_deg -> 0 (``cycles`` times), radians, 1x1.

    The paper's position task of the multi-force experiment: "a one-dimensional rotation along
    the knee's flexion-axis from 0 deg to 11.5 deg" with "maximum angular velocity ... 2.75
    deg/s". Each stroke is a quintic (``quintic_path`` in 1-D) whose peak rate is exactly
    ``rate_deg_s`` (stroke time 1.875 * 11.5 / 2.75 = 7.84 s), with a pause of ``pause_s`` at
    0 deg, at the peak and at the end.
    """
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    if not max_deg > 0.0:
        raise ValueError(f"max_deg must be positive, got {max_deg}")
    angles = [0.0] + [math.radians(max_deg), 0.0] * cycles
    return quintic_path(np.array(angles)[:, None], math.radians(rate_deg_s), pause_s, t_start)


def _stack_scalar(trajs: Sequence[PiecewisePolynomial], t_end: float) -> PiecewisePolynomial:
    """Stack scalar trajectories with different breaks into one (n x 1) trajectory.

    Drake needs one set of breaks for all rows, so the union of the breaks is taken and every
    row's polynomial is re-expanded about the start of each merged interval (a Taylor shift
    p(u + delta), exact for polynomials).
    """
    t0 = min(tr.start_time() for tr in trajs)
    all_breaks = np.unique(np.concatenate([tr.get_segment_times() for tr in trajs] + [[t_end]]))
    all_breaks = all_breaks[(all_breaks >= t0) & (all_breaks <= t_end)]
    keep = np.concatenate([[True], np.diff(all_breaks) > 1e-9])  # drop near-duplicate breaks
    all_breaks = all_breaks[keep]
    matrices = []
    for a, b in zip(all_breaks[:-1], all_breaks[1:], strict=True):
        mid = 0.5 * (a + b)
        rows = []
        for tr in trajs:
            k = tr.get_segment_index(mid)
            coeffs = tr.getPolynomial(k, 0, 0).GetCoefficients()
            delta = a - tr.start_time(k)
            shifted = np.polynomial.Polynomial(coeffs)(np.polynomial.Polynomial([delta, 1.0]))
            rows.append([Polynomial(np.asarray(shifted.coef, dtype=float))])
        matrices.append(np.array(rows, dtype=object))
    return PiecewisePolynomial(matrices, [float(x) for x in all_breaks])


def knee_force_profile(
    duration: float,
    f_min: float = 10.0,
    f_max: float = 30.0,
    periods_s: Sequence[float] = (6.0, 8.0, 10.0),
    delays_s: Sequence[float] = (0.0, 1.5, 0.75),
    start_high: Sequence[bool] = (False, True, False),
    f_start: float | Sequence[float] = 10.0,
    t_start: float = 1.0,
    signs: Sequence[float] = (1.0, 1.0, 1.0),
) -> PiecewisePolynomial:
    """3-D force target of the knee experiment, components modulated in [f_min, f_max] (3x1).

    The paper modulates "the force components' magnitudes ... in a range from 10 to 30 N".
    Shape of component i (all C2, exact):

    * lead-in ``[0, t_start]``: quintic ramp from ``f_start[i]`` to the first level, which is
      ``f_max`` if ``start_high[i]`` else ``f_min``;
    * a hold of ``delays_s[i]`` at that level (de-phases the axes);
    * then alternating quintic rest-to-rest transitions f_min <-> f_max, each lasting
      ``periods_s[i] / 2`` (a smooth wave of period ``periods_s[i]``, peak rate
      1.875 (f_max - f_min) / (periods_s[i] / 2)), as long as a whole transition fits before
      ``duration``; the last level is then held to ``duration``.

    Different periods and phases make the three components vary independently. Magnitudes are
    multiplied by ``signs[i]`` (+1 or -1) to give the direction of each component, e.g. of the
    force the femur exerts on the tibia in the controller's task frame.
    """
    if not 0.0 <= f_min < f_max:
        raise ValueError(f"need 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    if not t_start > 0.0 or not duration > t_start:
        raise ValueError(f"need 0 < t_start < duration, got t_start={t_start}, {duration=}")
    fs = np.broadcast_to(np.asarray(f_start, dtype=float), (3,))
    for name, seq in (("periods_s", periods_s), ("delays_s", delays_s), ("signs", signs)):
        if len(seq) != 3:
            raise ValueError(f"{name} needs 3 entries, got {len(seq)}")
    if len(start_high) != 3:
        raise ValueError(f"start_high needs 3 entries, got {len(start_high)}")
    if any(p <= 0.0 for p in periods_s) or any(d < 0.0 for d in delays_s):
        raise ValueError(f"need periods_s > 0 and delays_s >= 0, got {periods_s}, {delays_s}")
    if any(abs(abs(s) - 1.0) > 0.0 for s in signs):
        raise ValueError(f"signs must be +1 or -1, got {signs}")

    rows = []
    for i in range(3):
        s = float(signs[i])
        level = f_max if start_high[i] else f_min
        polys = [_ramp_polynomial(s * fs[i], s * level, t_start)]
        times = [0.0, t_start]
        if delays_s[i] > 0.0:
            polys.append(Polynomial(s * level))
            times.append(min(duration, t_start + delays_s[i]))
        half = 0.5 * float(periods_s[i])
        while times[-1] + half <= duration:
            other = f_min if level == f_max else f_max
            polys.append(_ramp_polynomial(s * level, s * other, half))
            times.append(times[-1] + half)
            level = other
        if times[-1] < duration:
            polys.append(Polynomial(s * level))
            times.append(duration)
        rows.append(PiecewisePolynomial(polys, times))
    return _stack_scalar(rows, duration)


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
    return TaskTrajectories(
        name="contact",
        position=path,
        force=force,
        duration_s=path.end_time() + settle_s,
        t_task_start_s=path.start_time(),
        t_task_end_s=path.end_time(),
    )


def make_knee_task(
    max_deg: float = 11.5,
    rate_deg_s: float = 2.75,
    pause_s: float = 1.0,
    cycles: int = 1,
    t_start: float = 1.0,
    settle_s: float = 1.0,
    f_min: float = 10.0,
    f_max: float = 30.0,
    f_start: float | Sequence[float] = 10.0,
    periods_s: Sequence[float] = (6.0, 8.0, 10.0),
    signs: Sequence[float] = (1.0, 1.0, 1.0),
) -> TaskTrajectories:
    """The knee flexion task of Tables 2-3: flexion 0 -> 11.5 deg -> 0 and a 3-D force.

    Flexion and force modulation both start at ``t_start``; the force ramps in from
    ``f_start`` over ``[0, t_start]``. The measured window is the flexion's time range.
    """
    flexion = flexion_trajectory(max_deg, rate_deg_s, pause_s, cycles, t_start)
    duration = flexion.end_time() + settle_s
    force = knee_force_profile(
        duration,
        f_min=f_min,
        f_max=f_max,
        periods_s=periods_s,
        f_start=f_start,
        t_start=t_start,
        signs=signs,
    )
    return TaskTrajectories(
        name="knee",
        position=flexion,
        force=force,
        duration_s=duration,
        t_task_start_s=flexion.start_time(),
        t_task_end_s=flexion.end_time(),
    )

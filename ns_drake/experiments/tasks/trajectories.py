"""Trajectories as Drake ``PiecewisePolynomial``s: the task container, quintic paths
through waypoints, their arc length, and stacking scalar rows with different breaks.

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

from ns_drake.experiments.tasks.quintic import QUINTIC_PEAK_RATE, quintic_coefficients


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

    @classmethod
    def over_position(
        cls, name: str, position: PiecewisePolynomial, force: PiecewisePolynomial, settle_s: float
    ) -> TaskTrajectories:
        """Measured over the position trajectory's time range, simulated ``settle_s`` past
        its end (both experiments of the paper: the force lead-in is not measured)."""
        return cls(
            name=name,
            position=position,
            force=force,
            duration_s=position.end_time() + settle_s,
            t_task_start_s=position.start_time(),
            t_task_end_s=position.end_time(),
        )

    @property
    def window(self) -> tuple[float, float]:
        """(t_task_start_s, t_task_end_s): where the measures are taken."""
        return self.t_task_start_s, self.t_task_end_s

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


def _quintic_matrix(start: np.ndarray, end: np.ndarray, T: float) -> np.ndarray:
    return np.array(
        [[Polynomial(quintic_coefficients(a, b - a, T))] for a, b in zip(start, end, strict=True)],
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


def segment_endpoints(traj: PiecewisePolynomial) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    breaks, values, chords = segment_endpoints(traj)
    cumulative = np.concatenate([[0.0], np.cumsum(chords)])
    ts = np.clip(np.asarray(t, dtype=float), breaks[0], breaks[-1])
    flat = ts.ravel()
    k = np.clip(np.searchsorted(breaks, flat, side="right") - 1, 0, len(chords) - 1)
    x = traj.vector_values(flat).reshape(values.shape[1], flat.size)  # (d, n), one column a time
    out = cumulative[k] + np.linalg.norm(x.T - values[k], axis=1)
    if np.ndim(t) == 0:
        return float(out[0])
    return out.reshape(ts.shape)


def stack_rows(trajs: Sequence[PiecewisePolynomial], t_end: float) -> PiecewisePolynomial:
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


def bisect_time(fun, target: float, lo: float, hi: float, iterations: int = 80) -> float:
    """Time in [lo, hi] where the increasing function ``fun`` reaches ``target``."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if fun(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)

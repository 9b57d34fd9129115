"""Tests of ns_drake.tasks: the logo, quintic paths, force profiles and flexion.

Why: the controllers' feedforward is the derivative of these trajectories, and the paper's
task is specified by a few numbers (v_max 20/10 mm/s, pauses at corners, force 10-50 N, flexion
0-11.5 deg at <= 2.75 deg/s, knee forces 10-30 N). Each test checks one of those numbers or the
smoothness the control law relies on, by sampling the Drake trajectories densely or by reading
their segment polynomials exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.experiments import tasks
from ns_drake.experiments.tasks import (
    LOGO_WAYPOINTS_M,
    flexion_trajectory,
    knee_force_profile,
    logo_force_profile,
    make_contact_task,
    make_knee_task,
    path_arclength,
    polyline_length,
    quintic_path,
)

V_MAX = 0.02
PAUSE = 0.5
T0 = 2.0


@pytest.fixture(scope="module")
def logo_path() -> PiecewisePolynomial:
    return quintic_path(LOGO_WAYPOINTS_M, V_MAX, PAUSE, T0)


def segment_limits(traj: PiecewisePolynomial, k: int, order: int) -> tuple[np.ndarray, ...]:
    """Exact value of the ``order``-th derivative at the start and end of segment k."""
    d = traj.duration(k)
    start = np.array(
        [traj.getPolynomial(k, r, 0).EvaluateUnivariate(0.0, order) for r in range(traj.rows())]
    )
    end = np.array(
        [traj.getPolynomial(k, r, 0).EvaluateUnivariate(d, order) for r in range(traj.rows())]
    )
    return start, end


def assert_c2(traj: PiecewisePolynomial, tol: float) -> None:
    """Value, rate and acceleration agree on both sides of every interior break."""
    for k in range(1, traj.get_number_of_segments()):
        for order in range(3):
            _, left = segment_limits(traj, k - 1, order)
            right, _ = segment_limits(traj, k, order)
            np.testing.assert_allclose(left, right, rtol=0, atol=tol, err_msg=f"{k=} {order=}")


def is_pause(traj: PiecewisePolynomial, k: int) -> bool:
    return all(traj.getPolynomial(k, r, 0).GetDegree() == 0 for r in range(traj.rows()))


# ---------------------------------------------------------------- the logo


def test_logo_fits_the_plateau_and_segment_rules() -> None:
    w = LOGO_WAYPOINTS_M
    assert w.shape[1] == 2
    assert np.all(np.abs(w[:, 0]) <= 0.11) and np.all(np.abs(w[:, 1]) <= 0.075)
    centre = 0.5 * (w.min(axis=0) + w.max(axis=0))
    np.testing.assert_allclose(centre, 0.0, atol=1e-12)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    assert lengths.min() >= 0.015
    assert 0.5 <= polyline_length(w) <= 0.9
    np.testing.assert_array_equal(w[0], w[-1])  # closed


def test_logo_has_at_least_ten_corners() -> None:
    w = LOGO_WAYPOINTS_M
    d = np.diff(w, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # Closed: the start is a corner too (last edge -> first edge).
    turns = np.einsum("ij,ij->i", d, np.roll(d, -1, axis=0))
    corners = int(np.count_nonzero(turns < 1.0 - 1e-9))
    assert corners >= 10
    assert corners == len(w) - 1  # every waypoint is a real corner, no collinear filler


def test_logo_is_read_only() -> None:
    with pytest.raises(ValueError):
        LOGO_WAYPOINTS_M[0, 0] = 1.0


# ---------------------------------------------------------------- quintic_path


def test_peak_speed_equals_v_max(logo_path: PiecewisePolynomial) -> None:
    v = logo_path.derivative()
    ts = np.arange(logo_path.start_time(), logo_path.end_time(), 1e-3)
    speed = np.linalg.norm(v.vector_values(ts), axis=0)
    assert abs(speed.max() - V_MAX) < 1e-6
    # Every moving segment peaks at v_max exactly, in its middle.
    for k in range(logo_path.get_number_of_segments()):
        if is_pause(logo_path, k):
            continue
        tm = 0.5 * (logo_path.start_time(k) + logo_path.end_time(k))
        assert abs(np.linalg.norm(v.value(tm)) - V_MAX) < 1e-12
        tk = np.linspace(logo_path.start_time(k), logo_path.end_time(k), 2001)
        assert np.linalg.norm(v.vector_values(tk), axis=0).max() <= V_MAX * (1 + 1e-12)


def test_segment_duration_is_1_875_length_over_v_max(logo_path: PiecewisePolynomial) -> None:
    lengths = np.linalg.norm(np.diff(LOGO_WAYPOINTS_M, axis=0), axis=1)
    moves = [k for k in range(logo_path.get_number_of_segments()) if not is_pause(logo_path, k)]
    durations = np.array([logo_path.duration(k) for k in moves])
    np.testing.assert_allclose(durations, 1.875 * lengths / V_MAX, rtol=1e-12)


def test_rest_at_every_corner(logo_path: PiecewisePolynomial) -> None:
    for k in range(logo_path.get_number_of_segments()):
        for order in (1, 2):
            start, end = segment_limits(logo_path, k, order)
            np.testing.assert_allclose(start, 0.0, atol=1e-12)
            np.testing.assert_allclose(end, 0.0, atol=1e-12)


def test_path_is_c2(logo_path: PiecewisePolynomial) -> None:
    assert_c2(logo_path, tol=1e-12)
    # Also through Drake's own evaluation just left/right of each break.
    a = logo_path.derivative(2)
    for b in logo_path.get_segment_times()[1:-1]:
        np.testing.assert_allclose(a.value(b - 1e-9), a.value(b + 1e-9), atol=1e-9)


def test_path_passes_exactly_through_waypoints(logo_path: PiecewisePolynomial) -> None:
    moves = [k for k in range(logo_path.get_number_of_segments()) if not is_pause(logo_path, k)]
    assert len(moves) == len(LOGO_WAYPOINTS_M) - 1
    for i, k in enumerate(moves):
        start, end = segment_limits(logo_path, k, 0)
        np.testing.assert_allclose(start, LOGO_WAYPOINTS_M[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(end, LOGO_WAYPOINTS_M[i + 1], rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            logo_path.value(logo_path.end_time(k)).ravel(), LOGO_WAYPOINTS_M[i + 1], atol=1e-15
        )


def test_pauses_last_pause_s_at_start_and_each_waypoint(logo_path: PiecewisePolynomial) -> None:
    n = logo_path.get_number_of_segments()
    kinds = [is_pause(logo_path, k) for k in range(n)]
    # pause, move, pause, move, ..., pause: one pause per waypoint.
    assert kinds == [k % 2 == 0 for k in range(n)]
    assert sum(kinds) == len(LOGO_WAYPOINTS_M)
    for k in range(0, n, 2):
        assert logo_path.duration(k) == pytest.approx(PAUSE, abs=1e-12)
    assert logo_path.start_time() == T0
    # Before the start Drake clamps to the first waypoint, at rest.
    np.testing.assert_array_equal(logo_path.value(0.0).ravel(), LOGO_WAYPOINTS_M[0])
    np.testing.assert_array_equal(logo_path.derivative().value(0.0).ravel(), [0.0, 0.0])


def test_quintic_path_in_one_and_three_dimensions() -> None:
    one = quintic_path(np.array([0.0, 2.0, -1.0]), v_max=0.5, pause_s=0.0)
    assert one.rows() == 1 and one.get_number_of_segments() == 2
    assert one.duration(0) == pytest.approx(1.875 * 2.0 / 0.5)
    ts = np.linspace(one.start_time(), one.end_time(), 20001)
    assert np.abs(one.derivative().vector_values(ts)).max() == pytest.approx(0.5, abs=1e-6)
    assert_c2(one, tol=1e-12)
    w3 = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.2], [0.1, 0.2, 0.5]])
    three = quintic_path(w3, v_max=0.1, pause_s=0.25, t_start=1.0)
    assert three.rows() == 3
    np.testing.assert_allclose(three.value(three.end_time()).ravel(), w3[-1], atol=1e-15)
    assert three.end_time() == pytest.approx(1.0 + 3 * 0.25 + 1.875 * (0.3 + 0.3) / 0.1)


@pytest.mark.parametrize(
    "waypoints, v_max, pause",
    [
        (np.array([[0.0, 0.0], [0.0, 0.0]]), 0.1, 0.1),  # coincident waypoints
        (np.array([[0.0], [1.0]]), 0.0, 0.1),
        (np.array([[0.0], [1.0]]), 0.1, -1.0),
        (np.array([[0.0, 1.0]]), 0.1, 0.1),  # a single waypoint
        (np.array([[0.0], [np.nan]]), 0.1, 0.1),
    ],
)
def test_quintic_path_rejects_bad_input(waypoints: np.ndarray, v_max: float, pause: float) -> None:
    with pytest.raises(ValueError):
        quintic_path(waypoints, v_max, pause)


def test_path_arclength(logo_path: PiecewisePolynomial) -> None:
    total = polyline_length(LOGO_WAYPOINTS_M)
    assert path_arclength(logo_path, logo_path.end_time()) == pytest.approx(total, abs=1e-15)
    assert path_arclength(logo_path, 0.0) == 0.0
    assert isinstance(path_arclength(logo_path, 3.0), float)
    # Against the integral of the speed (trapezoid on a fine grid).
    ts = np.linspace(logo_path.start_time(), logo_path.end_time(), 400001)
    speed = np.linalg.norm(logo_path.derivative().vector_values(ts), axis=0)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(ts))])
    s = path_arclength(logo_path, ts)
    assert s.shape == ts.shape
    np.testing.assert_allclose(s, integral, atol=1e-8)
    assert np.all(np.diff(s) >= 0.0)


# ---------------------------------------------------------------- logo force profile


@pytest.fixture(scope="module")
def logo_force(logo_path: PiecewisePolynomial) -> PiecewisePolynomial:
    return logo_force_profile(logo_path, f_min=10.0, f_max=50.0, f_contact=4.0)


def test_force_stays_in_range_and_reaches_both_ends(
    logo_path: PiecewisePolynomial, logo_force: PiecewisePolynomial
) -> None:
    ts = np.arange(T0, logo_path.end_time() + 1.0, 1e-3)
    f = logo_force.vector_values(ts).ravel()
    assert f.min() >= 10.0 - 1e-9 and f.max() <= 50.0 + 1e-9
    assert f.max() == pytest.approx(50.0, abs=1e-6)
    assert f.min() == pytest.approx(10.0, abs=1e-9)
    assert logo_force.rows() == 1 and logo_force.cols() == 1


def test_force_is_f_min_in_every_pause(
    logo_path: PiecewisePolynomial, logo_force: PiecewisePolynomial
) -> None:
    for k in range(logo_path.get_number_of_segments()):
        if is_pause(logo_path, k):
            ts = np.linspace(logo_path.start_time(k), logo_path.end_time(k), 11)
            np.testing.assert_allclose(logo_force.vector_values(ts), 10.0, atol=1e-12)


def test_force_is_c2_and_its_derivative_matches_finite_differences(
    logo_path: PiecewisePolynomial, logo_force: PiecewisePolynomial
) -> None:
    assert_c2(logo_force, tol=1e-9)
    rng = np.random.default_rng(0)
    ts = rng.uniform(0.0, logo_path.end_time(), 500)
    h = 1e-5
    fd = (logo_force.vector_values(ts + h) - logo_force.vector_values(ts - h)) / (2 * h)
    np.testing.assert_allclose(logo_force.derivative().vector_values(ts), fd, atol=1e-5)


def test_every_edge_sees_at_least_one_full_swing(
    logo_path: PiecewisePolynomial, logo_force: PiecewisePolynomial
) -> None:
    for k in range(logo_path.get_number_of_segments()):
        if is_pause(logo_path, k):
            continue
        ts = np.linspace(logo_path.start_time(k), logo_path.end_time(k), 4001)
        assert logo_force.vector_values(ts).max() == pytest.approx(50.0, abs=1e-3)


def test_force_lead_in_ramps_from_contact_force(logo_force: PiecewisePolynomial) -> None:
    assert logo_force.start_time() == 0.0
    assert logo_force.value(0.0)[0, 0] == pytest.approx(4.0)
    assert logo_force.value(T0)[0, 0] == pytest.approx(10.0)
    ts = np.linspace(0.0, T0, 1001)
    f = logo_force.vector_values(ts).ravel()
    assert np.all(np.diff(f) >= -1e-12)
    assert logo_force.derivative().value(0.0)[0, 0] == pytest.approx(0.0, abs=1e-12)


def test_force_pattern_is_a_function_of_arc_length() -> None:
    """The same force at the same place along the logo, at 20 and at 10 mm/s."""
    fast, slow = make_contact_task(20.0), make_contact_task(10.0)
    s_query = np.linspace(0.0, polyline_length(LOGO_WAYPOINTS_M), 301)[1:-1]

    def force_at(task: tasks.TaskTrajectories) -> np.ndarray:
        ts = np.linspace(task.t_task_start_s, task.t_task_end_s, 200001)
        s = path_arclength(task.position, ts)
        # Moving samples only (s strictly increasing), then interpolate time at s_query.
        moving = np.concatenate([[True], np.diff(s) > 0])
        t_at = np.interp(s_query, s[moving], ts[moving])
        return task.force.vector_values(t_at).ravel()

    np.testing.assert_allclose(force_at(fast), force_at(slow), atol=0.05)


def test_force_profile_rejects_bad_input(logo_path: PiecewisePolynomial) -> None:
    with pytest.raises(ValueError):
        logo_force_profile(logo_path, f_min=50.0, f_max=10.0)
    with pytest.raises(ValueError):
        logo_force_profile(logo_path, wavelength_m=0.0)
    starts_at_zero = quintic_path(LOGO_WAYPOINTS_M, V_MAX, PAUSE, 0.0)
    with pytest.raises(ValueError):
        logo_force_profile(starts_at_zero, f_contact=5.0)  # no time for the lead-in


# ---------------------------------------------------------------- flexion


def test_flexion_peaks_at_11_5_deg_with_max_rate_2_75_deg_s() -> None:
    q = flexion_trajectory()
    ts = np.arange(0.0, q.end_time() + 1.0, 1e-3)
    angle = np.degrees(q.vector_values(ts).ravel())
    rate = np.degrees(q.derivative().vector_values(ts).ravel())
    assert angle.max() == pytest.approx(11.5, abs=1e-9)
    assert angle.min() == pytest.approx(0.0, abs=1e-12)
    assert np.abs(rate).max() == pytest.approx(2.75, abs=1e-6)
    assert np.degrees(q.value(q.end_time())[0, 0]) == pytest.approx(0.0, abs=1e-12)
    assert q.start_time() == 1.0
    stroke = 1.875 * 11.5 / 2.75
    assert q.end_time() == pytest.approx(1.0 + 3 * 1.0 + 2 * stroke)
    assert_c2(q, tol=1e-12)


def test_flexion_cycles() -> None:
    q = flexion_trajectory(max_deg=5.0, rate_deg_s=1.0, pause_s=0.5, cycles=3, t_start=0.0)
    moves = [k for k in range(q.get_number_of_segments()) if not is_pause(q, k)]
    assert len(moves) == 6
    peaks = [np.degrees(q.value(q.end_time(k))[0, 0]) for k in moves]
    np.testing.assert_allclose(peaks, [5.0, 0.0] * 3, atol=1e-12)


# ---------------------------------------------------------------- knee force


@pytest.fixture(scope="module")
def knee_force() -> PiecewisePolynomial:
    return knee_force_profile(20.0, f_min=10.0, f_max=30.0, f_start=(0.0, 5.0, 20.0))


def test_knee_force_components_stay_in_range_and_vary(knee_force: PiecewisePolynomial) -> None:
    assert knee_force.rows() == 3 and knee_force.cols() == 1
    assert knee_force.start_time() == 0.0 and knee_force.end_time() == 20.0
    ts = np.arange(1.0, 20.0, 1e-3)
    f = knee_force.vector_values(ts)
    assert f.min() >= 10.0 - 1e-9 and f.max() <= 30.0 + 1e-9
    np.testing.assert_allclose(f.min(axis=1), 10.0, atol=1e-6)
    np.testing.assert_allclose(f.max(axis=1), 30.0, atol=1e-6)
    # Independent: no two components are the same signal or a fixed copy of one another.
    corr = np.corrcoef(f)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.9)


def test_knee_force_lead_in(knee_force: PiecewisePolynomial) -> None:
    np.testing.assert_allclose(knee_force.value(0.0).ravel(), [0.0, 5.0, 20.0], atol=1e-12)
    # Axis 1 starts high (f_max), the others low (f_min).
    np.testing.assert_allclose(knee_force.value(1.0).ravel(), [10.0, 30.0, 10.0], atol=1e-12)


def test_knee_force_is_c2_with_exact_derivative(knee_force: PiecewisePolynomial) -> None:
    assert_c2(knee_force, tol=1e-9)
    rng = np.random.default_rng(1)
    ts = rng.uniform(0.0, 20.0, 500)
    h = 1e-5
    fd = (knee_force.vector_values(ts + h) - knee_force.vector_values(ts - h)) / (2 * h)
    np.testing.assert_allclose(knee_force.derivative().vector_values(ts), fd, atol=1e-5)
    # Peak rate of a transition of half a period P/2: 1.875 (f_max - f_min) / (P / 2).
    rate = knee_force.derivative().vector_values(np.arange(1.0, 20.0, 1e-3))
    np.testing.assert_allclose(
        np.abs(rate).max(axis=1), 1.875 * 20.0 / (0.5 * np.array([6.0, 8.0, 10.0])), rtol=1e-6
    )


def test_stacking_preserves_each_component() -> None:
    """The merged-breaks re-expansion reproduces the scalar rows exactly."""
    a = quintic_path(np.array([0.0, 1.0, 0.0]), 0.7, 0.3, 0.0)
    b = quintic_path(np.array([2.0, -1.0]), 0.9, 0.45, 0.1)
    stacked = tasks.stack_rows([a, b], 6.0)
    ts = np.linspace(0.0, 6.0, 3001)
    np.testing.assert_allclose(stacked.vector_values(ts)[0], a.vector_values(ts)[0], atol=1e-12)
    np.testing.assert_allclose(stacked.vector_values(ts)[1], b.vector_values(ts)[0], atol=1e-12)


def test_knee_force_signs() -> None:
    f = knee_force_profile(12.0, signs=(1.0, -1.0, 1.0))
    vals = f.vector_values(np.linspace(1.0, 12.0, 1001))
    assert np.all(vals[1] <= -10.0 + 1e-9) and np.all(vals[1] >= -30.0 - 1e-9)
    with pytest.raises(ValueError):
        knee_force_profile(12.0, signs=(1.0, 0.5, 1.0))
    with pytest.raises(ValueError):
        knee_force_profile(0.5, t_start=1.0)


# ---------------------------------------------------------------- task bundles


@pytest.mark.parametrize("speed", [20.0, 10.0])
def test_make_contact_task(speed: float) -> None:
    task = make_contact_task(speed_mm_s=speed)
    assert task.name == "contact"
    assert task.position.rows() == 2 and task.force.rows() == 1
    motion = 1.875 * polyline_length(LOGO_WAYPOINTS_M) / (speed * 1e-3)
    n_pauses = len(LOGO_WAYPOINTS_M)
    assert task.t_task_start_s == 2.0
    assert task.t_task_end_s == pytest.approx(2.0 + motion + 0.5 * n_pauses)
    assert task.duration_s == pytest.approx(task.t_task_end_s + 1.0)
    ts = np.linspace(0.0, task.duration_s, 5001)
    np.testing.assert_array_equal(
        task.velocity().vector_values(ts), task.position.derivative().vector_values(ts)
    )
    np.testing.assert_array_equal(
        task.force_rate().vector_values(ts), task.force.derivative().vector_values(ts)
    )


def test_make_knee_task() -> None:
    task = make_knee_task()
    assert task.name == "knee"
    assert task.position.rows() == 1 and task.force.rows() == 3
    assert task.t_task_start_s == 1.0
    assert task.t_task_end_s == pytest.approx(1.0 + 3.0 + 2 * 1.875 * 11.5 / 2.75)
    assert task.force.end_time() == pytest.approx(task.duration_s)
    t_peak = task.t_task_start_s + 1.0 + 1.875 * 11.5 / 2.75
    assert math.degrees(task.position.value(t_peak)[0, 0]) == pytest.approx(11.5, abs=1e-12)

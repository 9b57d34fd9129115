"""Tests of ns_drake.control.projections against closed forms and the paper's equations.

Why: every controller (null-space, hybrid baselines) is built on these few functions, and the
paper's claim (eq. 34/35/38 are exactly zero, eq. 32 is not) is only reproduced if the
projections are exact away from singularities and bounded near them. Layout of a task vector
is [w; v]: indices 0-2 rotational, 3-5 translational. The contact case selects S_x = [w_x, w_y,
w_z, v_x, v_y] (5 rows) and S_f = [v_z]; the knee case selects S_x = rotations, S_f =
translations (3 + 3 rows).

Tolerances: the pseudo-inverse is a Cholesky solve of the Gram matrix J J^T, whose rounding
error grows like eps * cond(J)^2, not eps * cond(J) as an SVD. Unit tests use Jacobians with
cond(J_x) < 1e3 and assert 1e-10; property tests over arbitrary Jacobians scale their tolerance
with eps * cond^2 where cond is the one the implementation actually inverts (see `_kappa`).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ns_drake.control.projections import (
    complement_selection,
    damped_pinv,
    fisher_mujtaba_coupling,
    force_jacobian_transpose,
    force_priority_coupling,
    kinematic_flexibility,
    kinematic_flexibility_matrix,
    null_space_cartesian_coupling,
    null_space_joint_coupling,
    null_space_projector,
    pinv,
    selection_matrix,
    solve_axes_together,
    transpose_flexibility,
)

EPS = np.finfo(float).eps
SIGMA_MIN = 1e-3  # defaults of projections.pinv
DAMPING_MAX = 0.05
SEEDS = range(8)
CONTACT_AXES = (0, 1, 2, 3, 4)  # w_x, w_y, w_z, v_x, v_y; force along v_z
KNEE_AXES = (0, 1, 2)  # rotations; 3-D force
AXES_CASES = [CONTACT_AXES, KNEE_AXES]
AXES_IDS = ["contact5+1", "knee3+3"]
KINDS = ["gaussian", "realistic"]


# ----------------------------------------------------------------------------- helpers


def _geometric_jacobian(rng: np.random.Generator) -> np.ndarray:
    """Spatial Jacobian [w; v] of a random 6R chain: unit joint axes, lever arms ~0.5 m."""
    z = rng.standard_normal((6, 3))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    origins = np.cumsum(rng.uniform(-0.25, 0.25, (6, 3)), axis=0)
    tool = origins[-1] + rng.uniform(-0.1, 0.1, 3)
    J = np.zeros((6, 6))
    for i in range(6):
        J[:3, i] = z[i]
        J[3:, i] = np.cross(z[i], tool - origins[i])
    return J


def _jacobian(kind: str, seed: int, axes=CONTACT_AXES) -> np.ndarray:
    """Seeded 6x6 Jacobian whose selected block S_x J has cond < 1e3 (redrawn if not)."""
    rng = np.random.default_rng(seed)
    while True:
        J = rng.standard_normal((6, 6)) if kind == "gaussian" else _geometric_jacobian(rng)
        if np.linalg.cond(J[list(axes)]) < 1e3 and np.linalg.cond(J) < 1e3:
            return J


def _kappa(J: np.ndarray) -> float:
    """Condition number of the Gram solve done by pinv: |J| / sigma_eff, sigma_eff >= ~1e-3.

    Exact branch: sigma_eff = sigma_min(J). Damped branch: the Gram matrix is J J^T + lam^2 I,
    so sigma_eff = sqrt(s^2 + lam^2), which lies in [SIGMA_MIN, DAMPING_MAX].
    """
    sv = np.linalg.svd(J, compute_uv=False)
    s = sv[-1]
    if s >= SIGMA_MIN:
        return sv[0] / s
    lam2 = DAMPING_MAX**2 * (1.0 - (s / SIGMA_MIN) ** 2)
    return sv[0] / np.sqrt(s * s + lam2)


def _predicted_pinv_singular_values(J: np.ndarray) -> np.ndarray:
    """Singular values of pinv(J) derived from the implementation's variable damping."""
    sv = np.linalg.svd(J, compute_uv=False)
    s = sv[-1]
    if s >= SIGMA_MIN:
        return 1.0 / sv
    lam = DAMPING_MAX * np.sqrt(1.0 - (s / SIGMA_MIN) ** 2)
    return sv / (sv * sv + lam * lam)


def _with_singular_values(rng: np.random.Generator, sv, n: int = 6) -> np.ndarray:
    """A random m x n matrix U diag(sv) V^T with exactly the given singular values."""
    m = len(sv)
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return U @ np.diag(sv) @ V[:, :m].T


def _rel(value: float, *norms: float) -> float:
    """|value| divided by the product of the given vector norms."""
    return abs(value) / float(np.prod(norms))


# ----------------------------------------------------------------------------- selection


def test_selection_matrix_is_rows_of_identity_in_given_order():
    """S picks the listed axes, in the listed order, out of a 6-vector."""
    S = selection_matrix([4, 0, 2])
    assert S.shape == (3, 6)
    np.testing.assert_array_equal(S, np.eye(6)[[4, 0, 2]])
    x = np.array([10.0, 11, 12, 13, 14, 15])
    np.testing.assert_array_equal(S @ x, [14.0, 10.0, 12.0])
    assert selection_matrix([1, 3], dim=4).shape == (2, 4)
    assert selection_matrix([]).shape == (0, 6)


@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
def test_complement_selection_partitions_the_task_space(axes):
    """S_x and S_f are disjoint, cover all 6 axes: S_x^T S_x + S_f^T S_f = I, S_x S_f^T = 0."""
    S_x, S_f = selection_matrix(axes), complement_selection(axes)
    assert S_x.shape[0] + S_f.shape[0] == 6
    np.testing.assert_array_equal(S_x.T @ S_x + S_f.T @ S_f, np.eye(6))
    np.testing.assert_array_equal(S_x @ S_f.T, np.zeros((len(axes), 6 - len(axes))))
    np.testing.assert_array_equal(
        S_f, np.eye(6)[[a for a in range(6) if a not in axes]]
    )  # increasing order


def test_complement_selection_of_contact_case_is_v_z():
    """The contact case's force selection is the single row picking v_z (index 5)."""
    np.testing.assert_array_equal(complement_selection(CONTACT_AXES), [[0, 0, 0, 0, 0, 1.0]])
    np.testing.assert_array_equal(complement_selection(KNEE_AXES), np.eye(6)[3:])


@pytest.mark.parametrize(
    ("axes", "dim"), [([0, 0], 6), ([1, 2, 1], 6), ([6], 6), ([-1], 6), ([3], 3), ([0, 9], 6)]
)
def test_selection_matrix_rejects_repeated_or_out_of_range_axes(axes, dim):
    """Repeated or out-of-range axes raise ValueError instead of a silently wrong S."""
    with pytest.raises(ValueError):
        selection_matrix(axes, dim)


@pytest.mark.parametrize("axes", [[6], [0, 0], [-1]])
def test_complement_selection_rejects_bad_axes(axes):
    """complement_selection([6]) silently returns I (all axes force-controlled)."""
    with pytest.raises(ValueError):
        complement_selection(axes)


# ----------------------------------------------------------------------------- pinv


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", [*AXES_CASES, tuple(range(6))], ids=[*AXES_IDS, "full6"])
@pytest.mark.parametrize("seed", SEEDS)
def test_pinv_matches_numpy_and_penrose_conditions(seed, axes, kind):
    """For well-conditioned J_x, pinv is the Moore-Penrose inverse to 1e-10 (all 4 conditions)."""
    J_x = _jacobian(kind, seed, axes)[list(axes)]
    X = pinv(J_x)
    P = np.linalg.pinv(J_x)
    scale = np.linalg.norm(P, 2)
    assert X.shape == (6, len(axes))
    np.testing.assert_allclose(X, P, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(J_x @ X @ J_x, J_x, rtol=0, atol=1e-10 * np.linalg.norm(J_x, 2))
    np.testing.assert_allclose(X @ J_x @ X, X, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(J_x @ X, (J_x @ X).T, rtol=0, atol=1e-10)
    np.testing.assert_allclose(X @ J_x, (X @ J_x).T, rtol=0, atol=1e-10)
    # Full row rank: J_x J_x^# = I (the position loop reproduces xdot_x exactly).
    np.testing.assert_allclose(J_x @ X, np.eye(len(axes)), rtol=0, atol=1e-10)


def test_pinv_of_a_hand_computed_row():
    """pinv of a row a is a^T / |a|^2 (eq. 2, 1x1 Gram); damped: a^T / (|a|^2 + lam^2)."""
    a = np.array([[1.0, 2.0, 2.0]])
    np.testing.assert_allclose(pinv(a), a.T / 9.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(damped_pinv(a, 2.0), a.T / 13.0, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- null space


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_null_space_projector_is_an_orthogonal_projector_onto_ker_jx(seed, axes, kind):
    """N_x (eq. 4) is symmetric, idempotent, annihilated by J_x, of rank n - rank(J_x)."""
    J_x = _jacobian(kind, seed, axes)[list(axes)]
    N = null_space_projector(J_x)
    np.testing.assert_allclose(N @ N, N, rtol=0, atol=1e-10)
    np.testing.assert_allclose(N, N.T, rtol=0, atol=1e-10)
    np.testing.assert_allclose(J_x @ N, 0.0, rtol=0, atol=1e-10 * np.linalg.norm(J_x, 2))
    assert np.linalg.matrix_rank(N, tol=1e-6) == 6 - np.linalg.matrix_rank(J_x) == 6 - len(axes)
    eig = np.linalg.eigvalsh((N + N.T) / 2)
    np.testing.assert_allclose(eig, [0.0] * len(axes) + [1.0] * (6 - len(axes)), atol=1e-10)
    # Same as the projector built from the SVD null-space basis.
    V0 = np.linalg.svd(J_x)[2][len(axes) :].T
    np.testing.assert_allclose(N, V0 @ V0.T, rtol=0, atol=1e-10)


def test_null_space_projector_uses_a_given_pinv():
    """Passing J^# explicitly gives I - J^# J with that J^# (no recomputation)."""
    J = np.array([[1.0, 0.0, 0.0]])
    N = null_space_projector(J, np.array([[0.5], [0.0], [0.0]]))
    np.testing.assert_array_equal(N, np.diag([0.5, 1.0, 1.0]))


def test_null_space_projector_of_rank_deficient_jx_via_svd_fallback():
    """With a zero row the Cholesky fails; the SVD fallback gives rank N = n - rank(J_x)."""
    J_x = _jacobian("gaussian", 0, KNEE_AXES)[list(KNEE_AXES)]
    J_x[2] = 0.0
    N = null_space_projector(J_x, damped_pinv(J_x, 0.0))
    assert np.linalg.matrix_rank(N, tol=1e-8) == 6 - 2
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(J_x @ N, 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- k_n (eq. 10)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_kinematic_flexibility_is_squared_norm_of_projected_direction(seed, axes, kind):
    """k_n = n^T J_p N J_p^T n = |N J_p^T n|^2 >= 0 for a symmetric idempotent N."""
    J = _jacobian(kind, seed, axes)
    rng = np.random.default_rng(100 + seed)
    J_p = J[3:]  # translational Jacobian at the contact point
    n_f = rng.standard_normal(3)
    n_f /= np.linalg.norm(n_f)
    N = null_space_projector(J[list(axes)])
    k_n = kinematic_flexibility(J_p, N, n_f)
    g = J_p.T @ n_f
    assert isinstance(k_n, float)
    assert k_n >= 0.0
    assert k_n == pytest.approx(np.linalg.norm(N @ g) ** 2, rel=1e-10, abs=1e-12)
    assert k_n <= g @ g * (1 + 1e-12)
    if axes == KNEE_AXES:  # 3-D null space, generic force direction: clearly flexible
        assert k_n > 1e-6 * (g @ g)


@pytest.mark.parametrize("seed", SEEDS)
def test_kinematic_flexibility_vanishes_in_row_space_of_jx(seed):
    """k_n = 0 when J_p^T n lies in the row space of J_x (null space cannot move along n)."""
    J = _jacobian("realistic", seed)
    N = null_space_projector(J[list(CONTACT_AXES)])
    # v_x is position-controlled, so J_p^T e_x is row 3 of J, a row of J_x.
    g2 = J[3] @ J[3]
    assert abs(kinematic_flexibility(J[3:], N, np.array([1.0, 0.0, 0.0]))) < 1e-10 * g2
    assert abs(kinematic_flexibility(J[3:], N, np.array([0.0, 1.0, 0.0]))) < 1e-10 * g2
    # ... whereas the force direction v_z keeps a strictly positive flexibility.
    assert kinematic_flexibility(J[3:], N, np.array([0.0, 0.0, 1.0])) > 1e-6 * (J[5] @ J[5])
    # Any combination J_x^T c of the rows gives zero, too.
    c = np.random.default_rng(seed).standard_normal(5)
    J_p = (J[list(CONTACT_AXES)].T @ c)[None, :]
    assert abs(kinematic_flexibility(J_p, N, np.array([1.0]))) < 1e-10 * (c @ c) * (J @ J.T).max()


def _planar_3r_tip(q: np.ndarray) -> np.ndarray:
    """Tip position of a planar 3R arm with unit links."""
    angles = np.cumsum(q)
    return np.array([np.cos(angles).sum(), np.sin(angles).sum()])


def test_kinematic_flexibility_planar_3r_hand_computed():
    """Planar 3R, q = (0, 90deg, 0), orientation position-controlled: k_n = 2/3 and 1/3.

    Tip (1, 2); J_p = [[-2, -2, -1], [1, 0, 0]]; J_x = [1, 1, 1] (phi = sum q), so
    N_x = I - 11^T/3 and k_n = |g|^2 - (1^T g)^2 / 3 with g = J_p^T n_f:
    n_f = e_x: g = (-2, -2, -1), 9 - 25/3 = 2/3; n_f = e_y: g = (1, 0, 0), 1 - 1/3 = 2/3;
    n_f = (1, 1)/sqrt(2): g = (-1, -2, -1)/sqrt(2), 3 - 8/3 = 1/3.
    """
    q = np.array([0.0, np.pi / 2, 0.0])
    J_p = np.array([[-2.0, -2.0, -1.0], [1.0, 0.0, 0.0]])
    h = 1e-6  # the hand-computed J_p is the Jacobian of the forward kinematics
    fd = np.column_stack(
        [(_planar_3r_tip(q + h * e) - _planar_3r_tip(q - h * e)) / (2 * h) for e in np.eye(3)]
    )
    np.testing.assert_allclose(fd, J_p, atol=1e-8)
    N_x = null_space_projector(np.ones((1, 3)))
    np.testing.assert_allclose(N_x, np.eye(3) - np.ones((3, 3)) / 3, atol=1e-15)
    assert kinematic_flexibility(J_p, N_x, np.array([1.0, 0.0])) == pytest.approx(2 / 3, abs=1e-14)
    assert kinematic_flexibility(J_p, N_x, np.array([0.0, 1.0])) == pytest.approx(2 / 3, abs=1e-14)
    n_d = np.array([1.0, 1.0]) / np.sqrt(2)
    assert kinematic_flexibility(J_p, N_x, n_d) == pytest.approx(1 / 3, abs=1e-14)
    # Without a position task (N = I) k_n is just |J_p^T n|^2 = 9.
    assert kinematic_flexibility(J_p, np.eye(3), np.array([1.0, 0.0])) == pytest.approx(9.0)


@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_flexibility_matrix_holds_every_axis_k_n_and_the_cross_terms(seed, axes):
    """The controllers' all-axes form of eq. 10/22 agrees with the per-axis function.

    Why: the laws compute k_i as the diagonal of G = (J_p^T D^T)^T N J_p^T D^T and the
    Fisher-Mujtaba k_i as |J_p^T d_i|^2; a wrong transpose or row picked in either would
    give another axis's flexibility, which these closed forms catch.
    """
    J = _jacobian("realistic", seed, axes)
    rng = np.random.default_rng(200 + seed)
    D = rng.standard_normal((3, 3))
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    JpD = force_jacobian_transpose(J, D)
    np.testing.assert_allclose(JpD, J[3:].T @ D.T, rtol=0, atol=1e-15)
    N = null_space_projector(J[list(axes)])
    G = kinematic_flexibility_matrix(JpD, N @ JpD)
    scale = np.abs(J[3:]).max() ** 2
    for i in range(3):
        k_i = kinematic_flexibility(J[3:], N, D[i])
        assert G[i, i] == pytest.approx(k_i, rel=1e-10, abs=1e-12 * scale)
        for j in range(3):  # off-diagonal: d_i^T J_p N J_p^T d_j, symmetric
            assert G[i, j] == pytest.approx((N @ JpD[:, i]) @ (N @ JpD[:, j]), abs=1e-12 * scale)
    # With N = I the diagonal is |J_p^T d_i|^2 (eq. 10 without a position task).
    free = transpose_flexibility(JpD)
    for i in range(3):
        k_free = kinematic_flexibility(J[3:], np.eye(6), D[i])
        assert free[i] == pytest.approx(k_free, rel=1e-12)


def test_solve_axes_together_compensates_the_cross_terms():
    """(G + k_min I) x = b: with k_min = 0 the cross terms are undone exactly."""
    G = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.25], [0.0, 0.25, 3.0]])
    b = np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(G @ solve_axes_together(G, b, 0.0), b, atol=1e-14)
    x = solve_axes_together(G, b, 0.1)
    np.testing.assert_allclose((G + 0.1 * np.eye(3)) @ x, b, atol=1e-14)
    # A rank-deficient G stays solvable with the floor.
    assert np.all(np.isfinite(solve_axes_together(np.ones((2, 2)), np.ones(2), 1e-4)))


# ----------------------------------------------------------------------------- eq. 32-38


def _draw(seed: int, axes, kind: str):
    """J, S_x, S_f, xdot_x (m_x), xdot_f (m_f, eq. 30/38) and a 6-D xdot_f (eq. 33-35)."""
    J = _jacobian(kind, seed, axes)
    rng = np.random.default_rng(1000 + seed)
    S_x, S_f = selection_matrix(axes), complement_selection(axes)
    xx, xf = rng.standard_normal(len(axes)), rng.standard_normal(6 - len(axes))
    return J, S_x, S_f, xx, xf, rng.standard_normal(6)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
def test_eq32_fisher_mujtaba_coupling_is_nonzero_and_matches_closed_form(axes, kind):
    """Eq. 32 = xdot_x^T S_x J J^T S_f^T xdot_f (J_x J_x^# = I), |.| > 1e-3 |a||b| in >= 90%."""
    nonzero = 0
    for seed in range(200):
        J, S_x, S_f, xx, xf, _ = _draw(seed, axes, kind)
        value = fisher_mujtaba_coupling(J, S_x, S_f, xx, xf)
        closed = xx @ (S_x @ J @ J.T @ S_f.T) @ xf
        assert value == pytest.approx(closed, rel=1e-9, abs=1e-12)
        a = S_x @ J @ pinv(S_x @ J) @ xx
        b = S_x @ J @ (S_f @ J).T @ xf
        nonzero += _rel(value, np.linalg.norm(a), np.linalg.norm(b)) > 1e-3
    assert nonzero >= 180


@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
def test_eq32_vanishes_when_position_and_force_rows_are_orthogonal(axes):
    """Counterexample: J with orthonormal rows (S_x J J^T S_f^T = 0) makes eq. 32 vanish."""
    Q, _ = np.linalg.qr(np.random.default_rng(7).standard_normal((6, 6)))
    S_x, S_f = selection_matrix(axes), complement_selection(axes)
    rng = np.random.default_rng(8)
    xx, xf = rng.standard_normal(len(axes)), rng.standard_normal(6 - len(axes))
    assert abs(fisher_mujtaba_coupling(Q, S_x, S_f, xx, xf)) < 1e-12 * np.linalg.norm(xx) * (
        np.linalg.norm(xf)
    )
    # The same J with one column scaled breaks the orthogonality and the coupling returns.
    Q2 = Q @ np.diag([1, 1, 1, 1, 1, 3.0])
    assert abs(fisher_mujtaba_coupling(Q2, S_x, S_f, xx, xf)) > 1e-3


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_eq34_cartesian_split_is_orthogonal(seed, axes, kind):
    """Eq. 34 is zero: J_x N_x J^T xdot_f itself vanishes (normalised by |J_x||J^T xdot_f|)."""
    J, S_x, _, xx, _, xf = _draw(seed, axes, kind)
    J_x = S_x @ J
    N_x = null_space_projector(J_x)
    a = J_x @ pinv(J_x) @ xx
    g = J.T @ xf
    scale = np.linalg.norm(J_x, 2) * np.linalg.norm(g)
    # The second addend is rounding noise, so relative-to-|b| would be meaningless.
    assert np.linalg.norm(J_x @ N_x @ g) < 1e-10 * scale
    value = null_space_cartesian_coupling(J, S_x, xx, xf)
    assert _rel(value, np.linalg.norm(a), scale) < 1e-10
    np.testing.assert_allclose(a, xx, atol=1e-10 * np.linalg.norm(xx))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_eq35_joint_velocities_are_orthogonal(seed, axes, kind):
    """Eq. 35: q_x = J_x^# xdot_x and q_f = N_x J^T xdot_f are orthogonal to 1e-10 relative."""
    J, S_x, S_f, xx, xf_sel, xf = _draw(seed, axes, kind)
    J_x = S_x @ J
    a = pinv(J_x) @ xx
    b = null_space_projector(J_x) @ J.T @ xf
    assert np.linalg.norm(b) > 1e-6 * np.linalg.norm(J.T @ xf)  # not rounding noise
    assert _rel(null_space_joint_coupling(J, S_x, xx, xf), np.linalg.norm(a), np.linalg.norm(b)) < (
        1e-10
    )
    # The Fisher-Mujtaba force velocity (S_f J)^T xdot_f of eq. 30 is not orthogonal.
    b_fm = (S_f @ J).T @ xf_sel
    assert _rel(a @ b_fm, np.linalg.norm(a), np.linalg.norm(b_fm)) > 1e-6


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("axes", AXES_CASES, ids=AXES_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_eq38_force_priority_is_orthogonal(seed, axes, kind):
    """Eq. 38 (corrected): N_f (S_x J)^# xdot_x is orthogonal to (S_f J)^T xdot_f."""
    J, S_x, S_f, xx, xf, _ = _draw(seed, axes, kind)
    J_f = S_f @ J
    a = null_space_projector(J_f) @ pinv(S_x @ J) @ xx
    b = J_f.T @ xf
    assert np.linalg.norm(a) > 1e-3 * np.linalg.norm(pinv(S_x @ J) @ xx)
    value = force_priority_coupling(J, S_x, S_f, xx, xf)
    assert _rel(value, np.linalg.norm(a), np.linalg.norm(b)) < 1e-10
    assert value == pytest.approx(a @ b, abs=1e-12 * np.linalg.norm(a) * np.linalg.norm(b))


def test_eq38_as_printed_would_be_vacuous():
    """The printed N_f (S_f J)^# is identically 0, which is why the code uses (S_x J)^#."""
    J, _, S_f, _, _, _ = _draw(0, KNEE_AXES, "realistic")
    J_f = S_f @ J
    np.testing.assert_allclose(null_space_projector(J_f) @ pinv(J_f), 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- damping


def _singular_examples():
    """Near/exactly singular 6x6 Jacobians: a row scaled by 1e-9, two identical rows."""
    J1 = _jacobian("realistic", 3)
    J1[5] *= 1e-9
    J2 = _jacobian("realistic", 4)
    J2[5] = J2[4]
    return [pytest.param(J1, id="row*1e-9"), pytest.param(J2, id="duplicate-row")]


@pytest.mark.parametrize("J", _singular_examples())
def test_pinv_near_singularity_is_finite_and_bounded(J):
    """At a singularity lam = damping_max, so |J^# x| <= |x| / (2 lam) = 10 |x|, finite."""
    X = pinv(J)
    assert np.all(np.isfinite(X))
    s = np.linalg.svd(J, compute_uv=False)[-1]
    lam = DAMPING_MAX * np.sqrt(1.0 - (s / SIGMA_MIN) ** 2)
    assert lam == pytest.approx(DAMPING_MAX, rel=1e-9)
    x = np.random.default_rng(0).standard_normal((6, 50))
    assert np.all(np.linalg.norm(X @ x, axis=0) <= np.linalg.norm(x, axis=0) / (2 * lam) + 1e-12)
    # It is exactly the damped least-squares inverse V diag(s / (s^2 + lam^2)) U^T.
    U, sv, Vt = np.linalg.svd(J)
    np.testing.assert_allclose(X, Vt.T @ np.diag(sv / (sv**2 + lam**2)) @ U.T, atol=1e-10)
    N = null_space_projector(J)
    assert np.all(np.isfinite(N))
    eig = np.linalg.eigvalsh((N + N.T) / 2)
    assert eig.min() >= -1e-10 and eig.max() <= 1 + 1e-10
    assert eig.max() > 0.99  # the (near) singular direction is passed to the null space


def test_damped_pinv_norm_is_at_most_one_over_two_lambda_and_attains_it():
    """damped_pinv(J, lam) has singular values s/(s^2+lam^2) <= 1/(2 lam), equal at s = lam."""
    lam = 0.05
    J = _with_singular_values(np.random.default_rng(1), [3.0, 1.0, 0.3, lam, 1e-3, 0.0])
    norm = np.linalg.norm(damped_pinv(J, lam), 2)
    assert norm == pytest.approx(1 / (2 * lam), rel=1e-9)
    for seed in range(20):
        J = np.random.default_rng(seed).uniform(-2, 2, (6, 6))
        J[seed % 6] *= 1e-9
        assert np.linalg.norm(damped_pinv(J, lam), 2) <= 1 / (2 * lam) * (1 + 1e-9)


def test_pinv_damping_is_continuous_at_sigma_min():
    """Just below and above sigma_min the variable damping gives (nearly) the same inverse."""
    rng = np.random.default_rng(2)
    U, _ = np.linalg.qr(rng.standard_normal((5, 5)))
    V, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    below = pinv(U @ np.diag([2, 1, 0.5, 0.1, SIGMA_MIN * (1 - 1e-8)]) @ V[:, :5].T)
    above = pinv(U @ np.diag([2, 1, 0.5, 0.1, SIGMA_MIN * (1 + 1e-8)]) @ V[:, :5].T)
    np.testing.assert_allclose(below, above, rtol=0, atol=1e-3 * np.linalg.norm(above, 2))
    assert np.linalg.norm(below, 2) == pytest.approx(1 / SIGMA_MIN, rel=1e-3)


def test_damped_pinv_without_damping_falls_back_to_svd_on_singular_gram():
    """An exactly singular J (zero row) with damping 0 gives np.linalg.pinv, not inf/nan."""
    J = _jacobian("gaussian", 5)
    J[2] = 0.0
    X = damped_pinv(J, 0.0)
    assert np.all(np.isfinite(X))
    np.testing.assert_allclose(X, np.linalg.pinv(J), atol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_damped_pinv_without_damping_is_finite_generalized_inverse_on_duplicate_rows(seed):
    """Two identical rows, damping 0: finite, J X J = J and X J is the row-space projector."""
    J = np.random.default_rng(seed).uniform(-2, 2, (6, 6))
    J[5] = J[2]
    X = damped_pinv(J, 0.0)
    assert np.all(np.isfinite(X))
    np.testing.assert_allclose(J @ X @ J, J, atol=1e-10)
    P = np.linalg.pinv(J)
    np.testing.assert_allclose(X @ J, P @ J, atol=1e-10)


def test_damped_pinv_without_damping_is_moore_penrose_on_duplicate_rows():
    """Docstring: a numerically singular Gram uses the SVD pinv; here X differs by 0.24."""
    a = [0.3, 0.7, 1.1]
    J = np.array([a, a])
    np.testing.assert_allclose(damped_pinv(J, 0.0), np.linalg.pinv(J), atol=1e-8)


# ----------------------------------------------------------------------------- properties

_entries = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False, width=64)
# Velocity/force vectors: 0 or |x| in [1e-6, 2], so that norms (sums of squares) do not
# underflow to 0 and make "relative to |a||b|" meaningless; J itself may hold any value.
_vec_entries = st.one_of(st.just(0.0), st.floats(1e-6, 2.0), st.floats(-2.0, -1e-6))


@st.composite
def jacobians(draw):
    """Any 6x6 J in [-2, 2]: full, low-rank products, duplicate or tiny rows, zero columns."""
    kind = draw(st.sampled_from(["full", "low_rank", "duplicate_row", "tiny_row"]))
    if kind == "low_rank":
        k = draw(st.integers(0, 5))
        A = draw(arrays(np.float64, (6, k), elements=_entries))
        B = draw(arrays(np.float64, (k, 6), elements=_entries))
        return A @ B / max(k, 1)
    J = draw(arrays(np.float64, (6, 6), elements=_entries))
    i, j = draw(st.integers(0, 5)), draw(st.integers(0, 5))
    if kind == "duplicate_row":
        J[i] = J[j]
    elif kind == "tiny_row":
        J[i] *= draw(st.sampled_from([0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3]))
    return J


_PROPS = settings(max_examples=200, deadline=None)


@_PROPS
@given(J=jacobians())
def test_property_pinv_finite_and_norm_bounded(J):
    """|pinv(J)|_2 equals max s/(s^2+lam^2) (or 1/s_min), hence < 1/sigma_min for any J.

    Derivation: exact branch (s >= sigma_min): |J^#| = 1/s <= 1/sigma_min. Damped branch:
    lam^2 = dmax^2 (1 - s^2/sigma_min^2); the smallest-s gain s/(s^2+lam^2) increases to
    1/sigma_min as s -> sigma_min, and the peak 1/(2 lam) at sigma_i = lam is reached only if
    lam >= s, where lam >= dmax sqrt(3/4) > sigma_min / 2. So the sup is 1/sigma_min = 1000.
    """
    X = pinv(J)
    assert np.all(np.isfinite(X))
    norm = np.linalg.norm(X, 2)
    predicted = _predicted_pinv_singular_values(J).max()
    sv = np.linalg.svd(J, compute_uv=False)
    # pinv reads sigma_min off eigvalsh(J J^T), whose absolute error ~ eps |J|^2 moves lam^2
    # by that much relative to sigma_min^2; exact branch: Cholesky error ~ eps cond^2.
    tol = 10 * EPS * (_kappa(J) ** 2 + (sv[0] / SIGMA_MIN) ** 2) + 1e-12
    assert norm == pytest.approx(predicted, rel=tol, abs=1e-9)
    assert norm <= (1 / SIGMA_MIN) * (1 + 1e-6)
    if sv[-1] < 1e-6:  # at a singularity: damping_max bound
        assert norm <= 1 / (2 * DAMPING_MAX * np.sqrt(1 - 1e-6)) * (1 + 1e-9)


@_PROPS
@given(J=jacobians(), axes=st.sampled_from([CONTACT_AXES, KNEE_AXES, tuple(range(6))]))
def test_property_null_space_projector_eigenvalues_in_unit_interval(J, axes):
    """N = I - J_x^# J_x is finite and symmetric, eigenvalues in [0, 1] (1e-8 + cond^2 eps)."""
    J_x = J[list(axes)]
    N = null_space_projector(J_x)
    assert np.all(np.isfinite(N))
    tol = 1e-8 + 10 * EPS * _kappa(J_x) ** 2
    np.testing.assert_allclose(N, N.T, rtol=0, atol=tol)
    eig = np.linalg.eigvalsh((N + N.T) / 2)
    assert eig.min() >= -tol and eig.max() <= 1 + tol
    assert np.linalg.norm(J_x @ N, 2) <= np.linalg.norm(J_x, 2) * (1 + tol)


@_PROPS
@given(
    J=jacobians(),
    axes=st.sampled_from([CONTACT_AXES, KNEE_AXES]),
    n=arrays(np.float64, 3, elements=_vec_entries),
)
def test_property_kinematic_flexibility_finite_and_in_range(J, axes, n):
    """0 <= k_n <= |J_p^T n|^2 for the (possibly damped) projector N_x of any J."""
    assume(np.linalg.norm(n) > 1e-3)
    n_f = n / np.linalg.norm(n)
    N = null_space_projector(J[list(axes)])
    k_n = kinematic_flexibility(J[3:], N, n_f)
    g = J[3:].T @ n_f
    tol = (1e-8 + 10 * EPS * _kappa(J[list(axes)]) ** 2) * (g @ g) + 1e-300
    assert np.isfinite(k_n)
    assert -tol <= k_n <= g @ g + tol


# Three of the four kinds of jacobians() are rank-deficient or have tiny rows, so the
# assume() below rejects most draws and Hypothesis's filter health check failed about one
# run in six (measured on the code before issue 13 too). The examples that pass the
# assumption are checked as before; only the complaint about the rejection rate is off.
@settings(_PROPS, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    J=jacobians(),
    axes=st.sampled_from([CONTACT_AXES, KNEE_AXES]),
    xx=arrays(np.float64, 5, elements=_vec_entries),
    xf=arrays(np.float64, 6, elements=_vec_entries),
)
def test_property_eq35_zero_when_jx_well_conditioned(J, axes, xx, xf):
    """sigma_min(J_x) >= 1e-3: |eq. 35| <= 10 eps cond(J_x)^2 |J_x^# xdot_x| |J^T xdot_f|."""
    J_x = J[list(axes)]
    assume(np.linalg.svd(J_x, compute_uv=False)[-1] >= 1e-3)
    S_x = selection_matrix(axes)
    xx = xx[: len(axes)]
    value = null_space_joint_coupling(J, S_x, xx, xf)
    a = pinv(J_x) @ xx
    g = J.T @ xf
    assert np.isfinite(value)
    assert (
        abs(value)
        <= (1e-13 + 10 * EPS * _kappa(J_x) ** 2) * np.linalg.norm(a) * (np.linalg.norm(g)) + 1e-300
    )

"""The controllers the paper compares null-space division with, on joint-velocity level.

Each baseline is a ``TaskSpaceController`` (same ports, Context state, kinematics and
guards as ``NullSpaceController``) whose compiled step reuses the shared pieces of
``ns_drake.control.base``: ``task_velocity`` (closed-loop position/attitude task),
``force_demand`` (PT1 filter, error, guarded integral, eq. 25 fade, eq. 16 target dynamics
as a velocity v_des along each push direction d_i) and ``finish`` (joint speed scaling,
integration). Only the projection of the two loops into joint space differs, which is
what the paper's section "Investigation of the decoupling" is about:

* ``RaibertCraigController`` (eq. 1): both loops through the inverse of the full 6 x 6
  Jacobian, qdot = J^-1 (Sigma_x xdot_task + Sigma_f xdot_force);
* ``FisherMujtabaController`` (eq. 3 / 30): qdot = (S_x J)^# xdot_x + (S_f J)^T xdot_f,
  whose force part moves the position rows (eq. 31-32);
* ``TactileMotionController`` (eq. 7-14, Schuetz et al.): the null-space law with the
  collision-reaction target of eq. 13 (drive the contact force to zero);
* ``AdmittanceController``: a virtual mass-damper-spring per force axis (as ros2_control's
  admittance_controller) producing a Cartesian velocity, mapped like Raibert-Craig.

Notation as in ``ns_drake.control.null_space``: J = [J_w; J_p] is the TCP Jacobian in the
task frame K, S_x picks the position rows of [w; v], D (m x 3) holds the unit push
directions d_i (moving along d_i increases f_i), and S_f J = D J_p are the force rows.

A note on Raibert-Craig on velocity level: on a six-joint arm whose position rows and
force directions together span all six task rows (both experiments here), J^-1 maps each
Cartesian row exactly, so the force loop does not disturb the position rows at all: away
from singularities the law coincides with the null-space law with ``coupling="full"``
(N_x J_p^T d_i spans the same joint directions as the force columns of J^-1), up to that
law's k_n_min guard on its solve (~1% with the knee's three axes, nothing with one:
the flat-probe runs of tests/test_baselines.py are identical). The instability the paper
cites for eq. 1 (its refs. 24, 25) and the cross coupling Fisher and Mujtaba trace to the
full-rank Jacobian belong to its torque-level form and to tasks whose rows do not split
the space; the baseline is kept to show that equivalence on velocity level.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex

from ns_drake._jit import jit
from ns_drake.control import projections as proj
from ns_drake.control.base import (
    P_H,
    P_KMIN,
    P_THRESH,
    ControlGains,
    TaskSpaceController,
    finish,
    force_demand,
    jacobian_in_task_frame,
    task_velocity,
    write_diagnostics,
)
from ns_drake.control.null_space import null_space_step

__all__ = [
    "RaibertCraigController",
    "FisherMujtabaController",
    "TactileMotionController",
    "AdmittanceController",
    "AdmittanceParameters",
    "admittance_defaults",
    "raibert_craig_step",
    "fisher_mujtaba_step",
    "admittance_step",
    "task_jacobians",
    "closed_loop_coupling",
    "split_coupling",
]


# -------------------------------------------------------------------- compiled pieces


@jit
def _hybrid_velocities(J, xdot_task, S_idx, D, v_f):
    """Joint velocities of eq. 1 on velocity level: J^# Sigma_x xdot and J^# Sigma_f xdot.

    Sigma_x keeps the position rows of the 6-D task velocity; Sigma_f xdot_force is
    [0; D^T v_f] with the position rows removed (the constructor checks that the push
    directions have no component on them). Rows in neither set are commanded to zero
    velocity, as Raibert and Craig's selection does. J^# is the variably damped
    pseudo-inverse of the full Jacobian (exact inverse away from singularities, finite at
    them), so the two loops are exact Cartesian splits where J is invertible.
    """
    J_pinv = proj.pinv(J)
    x_pos = np.zeros(6)
    x_pos[S_idx] = xdot_task[S_idx]
    x_f = np.zeros(6)
    x_f[3:] = np.ascontiguousarray(D.T) @ v_f
    x_f[S_idx] = 0.0
    # The motion along each d_i that a unit force-loop velocity on axis i produces; 1 away
    # from singularities (reported as k_n: the "kinematic flexibility" of this mapping).
    m = D.shape[0]
    k = np.empty(m)
    for i in range(m):
        e = np.zeros(6)
        e[3:] = D[i]
        e[S_idx] = 0.0
        k[i] = D[i] @ (J[3:] @ (J_pinv @ e))
    return J_pinv @ x_pos, J_pinv @ x_f, k


@jit
def raibert_craig_step(
    J_W,
    R_WT,
    p_WT,
    R_W0,
    x_d,
    xdot_d,
    f_W,
    f_d,
    fdot_d,
    cmd,
    fstate,
    R_KW,
    R_WK,
    p_WK,
    S_idx,
    D,
    P,
    v_max,
    q_lo,
    q_hi,
    out_cmd,
    out_force,
    out_diag,
):
    """One update of eq. 1 on velocity level with the eq. 16 force law on each d_i."""
    n = J_W.shape[1]
    m = D.shape[0]
    J = jacobian_in_task_frame(J_W, R_KW)
    xdot_task, e = task_velocity(R_WT, p_WT, R_W0, x_d, xdot_d, R_KW, R_WK, p_WK, P)
    f_meas = D @ (R_KW @ f_W)
    f_filt, df, integral, weight, v_des = force_demand(
        f_meas, fstate[:m], fstate[m : 2 * m], f_d, fdot_d, P
    )
    # The position part of J^-1 Sigma_x xdot does not move along d_i (Sigma_f rows are
    # zero in it), so the force loop's Cartesian velocity is v_des itself: no xdot_pt term.
    qdot_x, qdot_n, k = _hybrid_velocities(J, xdot_task, S_idx, D, weight * v_des)
    xdot_pt = D @ (np.ascontiguousarray(J[3:]) @ qdot_x)

    q_cmd, qdot, qdot_n_f, scale = finish(
        qdot_x, qdot_n, fstate[2 * m : 2 * m + n], cmd[:n], v_max, q_lo, q_hi, P
    )
    out_cmd[:n] = q_cmd
    out_cmd[n:] = qdot
    out_force[:m] = f_filt
    out_force[m : 2 * m] = integral
    out_force[2 * m : 2 * m + n] = qdot_n_f
    write_diagnostics(
        out_diag, f_filt, df, integral, k, xdot_pt, weight, e, qdot_x, qdot_n_f, scale
    )


@jit
def fisher_mujtaba_step(
    J_W,
    R_WT,
    p_WT,
    R_W0,
    x_d,
    xdot_d,
    f_W,
    f_d,
    fdot_d,
    cmd,
    fstate,
    R_KW,
    R_WK,
    p_WK,
    S_idx,
    D,
    P,
    v_max,
    q_lo,
    q_hi,
    full_coupling,
    out_cmd,
    out_force,
    out_diag,
):
    """One update of eq. 30: qdot = (S_x J)^# xdot_x + (S_f J)^T xdot_f, no null space."""
    n = J_W.shape[1]
    m = D.shape[0]
    J = jacobian_in_task_frame(J_W, R_KW)
    xdot_task, e = task_velocity(R_WT, p_WT, R_W0, x_d, xdot_d, R_KW, R_WK, p_WK, P)
    J_x = np.ascontiguousarray(J[S_idx])
    qdot_x = proj.pinv(J_x) @ xdot_task[S_idx]
    JpD = np.ascontiguousarray(J[3:].T) @ np.ascontiguousarray(D.T)  # (S_f J)^T = J_p^T D^T
    f_meas = D @ (R_KW @ f_W)
    f_filt, df, integral, weight, v_des = force_demand(
        f_meas, fstate[:m], fstate[m : 2 * m], f_d, fdot_d, P
    )
    # k_i = d_i^T J_p J_p^T d_i: the motion along d_i per unit of xdot_f,i through the
    # transpose (eq. 10 with N = I). Dividing by it gives the force loop the same PT2 as
    # the null-space law along its own axis; what it does to the position rows (eq. 31)
    # and to the other force axes is left alone, which is the scheme's coupling (eq. 32).
    k = np.maximum(np.sum(JpD * JpD, axis=0), P[P_KMIN])
    xdot_pt = JpD.T @ qdot_x  # the position loop's motion along each d_i, compensated
    demand = weight * (v_des - xdot_pt)
    if full_coupling and m > 1:
        # The option the null-space law has: solve the axes together through
        # G0 = D J_p J_p^T D^T (diagonal: the k_i), so that one axis's velocity does not
        # push along another. The coupling into the position rows (eq. 31) stays.
        xdot_f = np.linalg.solve(JpD.T @ JpD + P[P_KMIN] * np.eye(m), demand)
    else:
        xdot_f = demand / k
    qdot_n = JpD @ xdot_f

    q_cmd, qdot, qdot_n_f, scale = finish(
        qdot_x, qdot_n, fstate[2 * m : 2 * m + n], cmd[:n], v_max, q_lo, q_hi, P
    )
    out_cmd[:n] = q_cmd
    out_cmd[n:] = qdot
    out_force[:m] = f_filt
    out_force[m : 2 * m] = integral
    out_force[2 * m : 2 * m + n] = qdot_n_f
    write_diagnostics(
        out_diag, f_filt, df, integral, k, xdot_pt, weight, e, qdot_x, qdot_n_f, scale
    )


@jit
def admittance_step(
    J_W,
    R_WT,
    p_WT,
    R_W0,
    x_d,
    xdot_d,
    f_W,
    f_d,
    fdot_d,
    cmd,
    fstate,
    R_KW,
    R_WK,
    p_WK,
    S_idx,
    D,
    P,
    A,
    v_max,
    q_lo,
    q_hi,
    out_cmd,
    out_force,
    out_diag,
):
    """One update of M xddot + D xdot + K x = f_d - f per axis, mapped like eq. 1.

    ``A`` = [M (m); D (m); K (m)]. The virtual state [x; xdot] (displacement and velocity
    along each d_i) is Context state after the shared force state.
    """
    n = J_W.shape[1]
    m = D.shape[0]
    J = jacobian_in_task_frame(J_W, R_KW)
    xdot_task, e = task_velocity(R_WT, p_WT, R_W0, x_d, xdot_d, R_KW, R_WK, p_WK, P)
    f_meas = D @ (R_KW @ f_W)
    f_filt, df, integral, weight, v_des = force_demand(
        f_meas, fstate[:m], fstate[m : 2 * m], f_d, fdot_d, P
    )
    M, Dm, K = A[:m], A[m : 2 * m], A[2 * m : 3 * m]
    base = 2 * m + n
    x_a = fstate[base : base + m].copy()
    v_a = fstate[base + m : base + 2 * m].copy()
    h = P[P_H]
    in_contact = f_filt >= P[P_THRESH]
    was_in_contact = fstate[:m] >= P[P_THRESH]
    for i in range(m):
        u = weight[i] * df[i]  # f_d - f: a force short of its target pushes in.
        if in_contact[i]:
            if not was_in_contact[i] and Dm[i] > 0.0:
                # Touch-down: start from the mass-damper's steady state for this error
                # instead of the approach speed; a heavy virtual mass would otherwise
                # carry the approach's momentum into a stiff contact (100 N on the knee
                # within 0.17 s at 8 mm/s).
                v_a[i] = min(max((u - K[i] * x_a[i]) / Dm[i], -abs(v_a[i])), abs(v_a[i]))
            # Implicit Euler in the damping and stiffness: stable for any M, D, K > 0 at
            # the control rate (semi-implicit Euler needs h D / M < 2).
            v_a[i] = (v_a[i] + h * (u - K[i] * x_a[i]) / M[i]) / (
                1.0 + h * Dm[i] / M[i] + h * h * K[i] / M[i]
            )
        else:
            # Out of contact a mass-damper tuned for contact creeps (v = df / D, 0.1 mm/s
            # on the knee), so every law gets the same guarded approach of force_demand.
            v_a[i] = weight[i] * v_des[i]
        x_a[i] += h * v_a[i]
    qdot_x, qdot_n, k = _hybrid_velocities(J, xdot_task, S_idx, D, v_a)
    xdot_pt = D @ (np.ascontiguousarray(J[3:]) @ qdot_x)

    q_cmd, qdot, qdot_n_f, scale = finish(
        qdot_x, qdot_n, fstate[2 * m : 2 * m + n], cmd[:n], v_max, q_lo, q_hi, P
    )
    out_cmd[:n] = q_cmd
    out_cmd[n:] = qdot
    out_force[:m] = f_filt
    out_force[m : 2 * m] = integral
    out_force[2 * m : 2 * m + n] = qdot_n_f
    out_force[base : base + m] = x_a
    out_force[base + m : base + 2 * m] = v_a
    write_diagnostics(
        out_diag, f_filt, df, integral, k, xdot_pt, weight, e, qdot_x, qdot_n_f, scale
    )


# -------------------------------------------------------------------- the LeafSystems

_PORTS_DOC = """
    Ports as ``ns_drake.control.base.TaskSpaceController``: ``wrench_measured`` is the
    tool-on-environment wrench [f; tau] in world, ``x_desired`` = [theta; p] and
    ``xdot_desired`` = [w; v] in the task frame K, one ``f_desired``/``fdot_desired``
    value per force axis; ``desired_state`` = [q_command; qdot_command] for the station's
    ``rx90b.desired_state``, from discrete state at ``rate_hz``. ``diagnostics`` has the
    layout of ``diagnostics_layout()``: ``qdot_x`` is the position loop's joint velocity
    and ``qdot_n`` the force loop's, whatever the projection.
"""


def _check_split(position_axes: Sequence[int], D: np.ndarray, kind: str) -> None:
    """Sigma_x and Sigma_f must not share a row: the force rows are zeroed on S_x."""
    for row in position_axes:
        if row >= 3 and np.any(np.abs(D[:, row - 3]) > 1e-12):
            raise ValueError(
                f"{kind}: force directions must have no component on the position row "
                f"{row} (v_{'xyz'[row - 3]}); got directions {D.tolist()}"
            )


class _BaselineController(TaskSpaceController):
    """A TaskSpaceController whose law is one of the compiled kernels above."""

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        position_axes: Sequence[int],
        force_directions: Sequence[Sequence[float]],
        gains: ControlGains,
        rate_hz: float = 4000.0,
        extra_state: int = 0,
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        super().__init__(
            plant=plant,
            robot=robot,
            tcp_frame=tcp_frame,
            X_WK=X_WK,
            position_axes=position_axes,
            force_directions=force_directions,
            gains=gains,
            rate_hz=rate_hz,
            extra_state=extra_state,
            max_force_n=max_force_n,
            stop_ramp_s=stop_ramp_s,
        )

    def _common(self, J_W, R_WT, p_WT, R_W0, x_d, xdot_d, f_W, f_d, fdot_d, cmd, fstate):
        """The kernels' leading arguments, in order, up to and including P."""
        return (
            J_W,
            R_WT,
            p_WT,
            np.ascontiguousarray(R_W0),
            x_d,
            xdot_d,
            f_W,
            f_d,
            fdot_d,
            cmd,
            fstate,
            self._R_KW,
            self._R_WK,
            self._p_WK,
            self._position_axes,
            self._D,
            self._P,
        )


class RaibertCraigController(_BaselineController):
    """Hybrid position/force control of Raibert and Craig (eq. 1) on joint-velocity level.

    .. pydrake_system::

        name: RaibertCraigController
        input_ports:
        - robot_state
        - wrench_measured
        - x_desired
        - xdot_desired
        - f_desired
        - fdot_desired
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    The law::

        qdot = J^# (Sigma_x xdot_task + Sigma_f xdot_force),
        xdot_force = sum_i [0; d_i] w_i v_des,i,

    with J the full 6 x 6 TCP Jacobian in K and J^# its variably damped pseudo-inverse
    (``projections.pinv``: the exact inverse away from singularities, finite at them, as
    a real implementation would guard it), Sigma_x the diagonal selection of the position
    rows and Sigma_f the push directions on the remaining rows. v_des,i is the eq. 16
    demand of ``force_demand`` (the same PT2 as the null-space law, for a fair
    comparison) and w_i its eq. 25 fade. See the module note: where the rows split the
    task space completely the law equals the null-space law with ``coupling="full"``.
    """

    __doc__ += _PORTS_DOC

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        position_axes: Sequence[int],
        force_directions: Sequence[Sequence[float]],
        gains: ControlGains,
        rate_hz: float = 4000.0,
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        """
        Args:
            plant: a finalized plant containing the robot (a private context is made).
            robot: the robot model instance; its positions are set from ``robot_state``.
            tcp_frame: the tool centre point frame.
            X_WK: the task frame K in world.
            position_axes: rows of [w; v] in K under position control (Sigma_x).
            force_directions: unit push directions d_i in K (Sigma_f), none of them with
                a component on a position row.
            gains: see ControlGains.
            rate_hz: update rate.
            max_force_n, stop_ramp_s: see TaskSpaceController (f_desired saturation and
                the safe stop's ramp).
        """
        super().__init__(
            plant=plant,
            robot=robot,
            tcp_frame=tcp_frame,
            X_WK=X_WK,
            position_axes=position_axes,
            force_directions=force_directions,
            gains=gains,
            rate_hz=rate_hz,
            max_force_n=max_force_n,
            stop_ramp_s=stop_ramp_s,
        )
        _check_split(position_axes, self._D, "RaibertCraigController")

    def _step(self, *args):
        raibert_craig_step(
            *self._common(*args),
            self._v_max,
            self._q_lo,
            self._q_hi,
            self._out_cmd,
            self._out_force,
            self._out_diag,
        )


class FisherMujtabaController(_BaselineController):
    """Hybrid control with the reduced Jacobians of Fisher and Mujtaba (eq. 3 / eq. 30).

    .. pydrake_system::

        name: FisherMujtabaController
        input_ports:
        - robot_state
        - wrench_measured
        - x_desired
        - xdot_desired
        - f_desired
        - fdot_desired
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    The law (eq. 30)::

        qdot = (S_x J)^# xdot_x + (S_f J)^T xdot_f,   (S_f J)^T = J_p^T D^T,
        xdot_f,i = w_i (v_des,i - xdot_pt,i) / k_i,   k_i = d_i^T J_p J_p^T d_i,

    the identity-weighted pseudo-inverse (eq. 2) for the position rows and the transposed
    force-selected Jacobian for the force rows, with no null-space filter. xdot_f is
    scaled so that each axis's own motion along d_i is the eq. 16 demand v_des,i of
    ``force_demand`` (k_i is eq. 10 with N = I; xdot_pt,i = d_i^T J_p (S_x J)^# xdot_x is
    the position loop's motion along d_i, compensated as in eq. 19). What the force
    term does to the position rows, S_x J (S_f J)^T xdot_f (eq. 31), is not removed: the
    dot product of eq. 32 is non-zero, and the position loop's feedback has to reject
    the disturbance after the fact.

    With several force axes the per-axis k_i leave the cross terms d_j^T J_p J_p^T d_i
    (i != j) of the transpose uncompensated; on the knee task that drives the forces
    apart until the safety monitor stops the run (measured: 100 N at 5.2-7.1 s for all
    six gain sets of scripts/compare_controllers.py). ``coupling="full"`` solves the
    axes together (the same option as ``NullSpaceController``'s), which isolates the
    coupling of eq. 31-32 into the position rows.
    """

    __doc__ += _PORTS_DOC

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        position_axes: Sequence[int],
        force_directions: Sequence[Sequence[float]],
        gains: ControlGains,
        rate_hz: float = 4000.0,
        coupling: str = "diagonal",
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        """
        Args:
            plant, robot, tcp_frame, X_WK, position_axes, force_directions, gains,
            rate_hz, max_force_n, stop_ramp_s: as ``NullSpaceController``.
            coupling: "diagonal" (each axis on its own k_i, as eq. 30 is usually
                scaled) or "full" (the force axes solved together).
        """
        if coupling not in ("diagonal", "full"):
            raise ValueError(f"coupling must be 'diagonal' or 'full', got {coupling!r}")
        super().__init__(
            plant=plant,
            robot=robot,
            tcp_frame=tcp_frame,
            X_WK=X_WK,
            position_axes=position_axes,
            force_directions=force_directions,
            gains=gains,
            rate_hz=rate_hz,
            max_force_n=max_force_n,
            stop_ramp_s=stop_ramp_s,
        )
        self._coupling = coupling

    def _step(self, *args):
        fisher_mujtaba_step(
            *self._common(*args),
            self._v_max,
            self._q_lo,
            self._q_hi,
            self._coupling == "full",
            self._out_cmd,
            self._out_force,
            self._out_diag,
        )


class TactileMotionController(_BaselineController):
    """Tactile motion control of Schuetz et al. (eq. 7-14): collision reaction in N_x.

    .. pydrake_system::

        name: TactileMotionController
        input_ports:
        - robot_state
        - wrench_measured
        - x_desired
        - xdot_desired
        - f_desired
        - fdot_desired
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    The law (eq. 7, 12-14 with the main task of eq. 17)::

        qdot = J_x^# xdot_t + N_x J_p^T d_i xdot_f,i,
        xdot_f,i = (-(2d/T) f_i - (1/T^2) int f_i dt - c xdot_pt,i) / (c k_i),

    i.e. eq. 14 in the sign convention of ``ns_drake.control.null_space`` (push direction
    d_i = -n_f). This is the null-space law of eq. 19 with the target force and its rate
    set to zero (eq. 13 is eq. 16 with f_d = 0), so it is computed by the same kernel.
    ``f_desired`` and ``fdot_desired`` are connected (same port contract) but not used:
    the law regulates every contact force to zero, and the diagnostics' ``f_error`` is
    the error of that target, -f. Two documented choices: the main task Jacobian is the
    selected J_x (with the whole 6-D task a six-joint arm has no null space to react
    in), and d_i is the nominal push direction rather than the measured force direction
    (which is undefined out of contact); with one axis on a flat surface they coincide.
    The shared guards stay on: below ``contact_threshold_n`` the integral freezes and the
    eq. 25 fade stops the reaction, so the tool comes to rest just off the surface.

    This law is designed for collision reaction, not for persistent contact: on the
    contact and knee tasks it never builds up the demanded force and releases any
    contact it is put in (the paper's point in "Tactile motion control"). It stays
    stable: its demand vanishes with the force.
    """

    __doc__ += _PORTS_DOC

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        position_axes: Sequence[int],
        force_directions: Sequence[Sequence[float]],
        gains: ControlGains,
        rate_hz: float = 4000.0,
        coupling: str = "diagonal",
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        """
        Args:
            plant, robot, tcp_frame, X_WK, position_axes, force_directions, gains,
            rate_hz, max_force_n, stop_ramp_s: as ``NullSpaceController``.
            coupling: "diagonal" (eq. 14 per axis, Schuetz et al.) or "full" (the axes
                solved together, as ``NullSpaceController``'s option).
        """
        if coupling not in ("diagonal", "full"):
            raise ValueError(f"coupling must be 'diagonal' or 'full', got {coupling!r}")
        super().__init__(
            plant=plant,
            robot=robot,
            tcp_frame=tcp_frame,
            X_WK=X_WK,
            position_axes=position_axes,
            force_directions=force_directions,
            gains=gains,
            rate_hz=rate_hz,
            max_force_n=max_force_n,
            stop_ramp_s=stop_ramp_s,
        )
        self._coupling = coupling
        self._zero = np.zeros(self._mf)

    def _step(self, J_W, R_WT, p_WT, R_W0, x_d, xdot_d, f_W, f_d, fdot_d, cmd, fstate):
        # eq. 13: the target force and its rate are zero whatever f_desired says.
        args = self._common(
            J_W, R_WT, p_WT, R_W0, x_d, xdot_d, f_W, self._zero, self._zero, cmd, fstate
        )
        null_space_step(
            *args,
            self._v_max,
            self._q_lo,
            self._q_hi,
            False,  # position priority: the reaction lives in N_x (eq. 7)
            self._coupling == "full",
            self._out_cmd,
            self._out_force,
            self._out_diag,
        )


class AdmittanceParameters:
    """Virtual mass [kg], damping [N s/m] and stiffness [N/m] per force axis."""

    def __init__(self, mass: Sequence[float], damping: Sequence[float], stiffness: Sequence[float]):
        self.mass = np.asarray(mass, dtype=float).ravel()
        self.damping = np.asarray(damping, dtype=float).ravel()
        self.stiffness = np.asarray(stiffness, dtype=float).ravel()
        if not (self.mass.size == self.damping.size == self.stiffness.size):
            raise ValueError("mass, damping and stiffness need one value per force axis")
        if np.any(self.mass <= 0) or np.any(self.damping < 0) or np.any(self.stiffness < 0):
            raise ValueError("admittance needs mass > 0, damping >= 0, stiffness >= 0")

    def __repr__(self) -> str:
        return (
            f"AdmittanceParameters(mass={self.mass.tolist()}, damping={self.damping.tolist()}, "
            f"stiffness={self.stiffness.tolist()})"
        )


def admittance_defaults(c: float, d: float, T: float, num_axes: int) -> AdmittanceParameters:
    """Mass and damping matched to the null-space law's (c, d, T); stiffness 0.

    K = 0: pure force tracking (a virtual spring would leave a steady force error
    K x = f_d - f). D = c T / (2 d): at steady state the admittance moves at
    v = (f_d - f) / D, which is then the proportional action 2d / (c T) of eq. 16/19, so
    both laws answer a force error with the same speed. M = D^2 / (4 c) = c T^2 / (16 d^2):
    closed with an environment of stiffness c, M s^2 + D s + c is critically damped, with
    a double pole at -4 d / T (the null-space loop's fast pole without its filter).
    What the admittance lacks is the law's integral and its fdot_d feedforward.

    Why not M = c T^2, D = 2 d c T (the PT2 of eq. 26 itself, closed with stiffness c):
    with d > 1 that PT2 has a slow pole near -1/(2 d T), which the null-space law cancels
    with the zero of its proportional term but a mass-damper cannot; with the knee's
    d = 20 it is an 8 s lag (measured: 24 N mean force error in the first 6 s of the knee
    task, against 0.8 N with these defaults). Contact gains (c 10 kN/m, d 1.2,
    T 0.16 s): M 11.1 kg, D 667 N s/m. Knee gains (c 250 kN/m, d 20, T 0.2 s): M 1.56 kg,
    D 1250 N s/m.
    """
    damping = c * T / (2.0 * d)
    mass = damping * damping / (4.0 * c)
    ones = np.ones(num_axes)
    return AdmittanceParameters(mass * ones, damping * ones, 0.0 * ones)


class AdmittanceController(_BaselineController):
    """Admittance control (as ros2_control's admittance_controller), per force axis.

    .. pydrake_system::

        name: AdmittanceController
        input_ports:
        - robot_state
        - wrench_measured
        - x_desired
        - xdot_desired
        - f_desired
        - fdot_desired
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    The law, per force axis i (x_i the virtual displacement along d_i, Context state)::

        M_i xddot_i + D_i xdot_i + K_i x_i = w_i (f_d,i - f_i),
        qdot = J^# (Sigma_x xdot_task + sum_i [0; d_i] xdot_i),

    integrated at the control rate (implicit Euler), f_i the PT1-filtered measured force
    of ``force_demand``, w_i its eq. 25 fade; the Cartesian velocity is mapped with the
    variably damped pseudo-inverse of the full 6-D task Jacobian like
    ``RaibertCraigController``. The force error enters with this sign because moving along
    d_i increases f_i (ros2's M a + D v + K x = F_ext - F_ref, with F_ext the force on the
    tool). ``fdot_desired`` is not used (ros2's controller has no force feedforward).
    While an axis is out of contact (f_i below ``contact_threshold_n``) it approaches
    with the shared guarded demand of ``force_demand`` (a mass-damper tuned for contact
    would creep towards it at df / D); at touch-down the virtual velocity restarts from
    the mass-damper's steady state (f_d - f - K x) / D, bounded by the approach speed, so
    the approach's momentum is not carried into the contact. Defaults:
    ``admittance_defaults``.
    """

    __doc__ += _PORTS_DOC

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        position_axes: Sequence[int],
        force_directions: Sequence[Sequence[float]],
        gains: ControlGains,
        rate_hz: float = 4000.0,
        admittance: AdmittanceParameters | None = None,
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        """
        Args:
            plant, robot, tcp_frame, X_WK, position_axes, force_directions, gains,
            rate_hz, max_force_n, stop_ramp_s: as ``RaibertCraigController``.
            admittance: virtual mass, damping and stiffness per force axis; None derives
                them from gains.c, gains.d, gains.T (``admittance_defaults``).
        """
        m = np.atleast_2d(np.asarray(force_directions, dtype=float)).shape[0]
        super().__init__(
            plant=plant,
            robot=robot,
            tcp_frame=tcp_frame,
            X_WK=X_WK,
            position_axes=position_axes,
            force_directions=force_directions,
            gains=gains,
            rate_hz=rate_hz,
            extra_state=2 * m,
            max_force_n=max_force_n,
            stop_ramp_s=stop_ramp_s,
        )
        _check_split(position_axes, self._D, "AdmittanceController")
        if admittance is None:
            admittance = admittance_defaults(gains.c, gains.d, gains.T, m)
        if admittance.mass.size != m:
            raise ValueError(f"admittance parameters for {admittance.mass.size} axes, need {m}")
        self._admittance = admittance
        self._A = np.concatenate([admittance.mass, admittance.damping, admittance.stiffness])

    @property
    def admittance(self) -> AdmittanceParameters:
        return self._admittance

    def _step(self, *args):
        admittance_step(
            *self._common(*args),
            self._A,
            self._v_max,
            self._q_lo,
            self._q_hi,
            self._out_cmd,
            self._out_force,
            self._out_diag,
        )


# -------------------------------------------------------------------- analysis


def task_jacobians(
    plant: MultibodyPlant,
    robot: ModelInstanceIndex,
    tcp_frame: Frame,
    X_WK: RigidTransform,
    q: np.ndarray,
) -> np.ndarray:
    """The TCP Jacobians [J_w; J_p] in K (robot columns) at logged positions: (N, 6, n)."""
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    R_KW = np.ascontiguousarray(X_WK.rotation().inverse().matrix())
    first = plant.get_joint(plant.GetJointIndices(robot)[0]).velocity_start()
    cols = np.arange(plant.num_velocities(robot)) + first
    out = np.empty((len(q), 6, cols.size))
    for i, qi in enumerate(np.asarray(q)):
        plant.SetPositions(context, robot, qi)
        J_W = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, tcp_frame, np.zeros(3), world, world
        )[:, cols]
        # Plain numpy (not the compiled jacobian_in_task_frame): analysis code stays
        # independent of the controllers' compiled cache.
        out[i, :3] = R_KW @ J_W[:3]
        out[i, 3:] = R_KW @ J_W[3:]
    return out


def closed_loop_coupling(
    J: np.ndarray,
    position_axes: Sequence[int],
    qdot_x: np.ndarray,
    qdot_n: np.ndarray,
) -> dict[str, np.ndarray]:
    """What a controller's force loop did to its position rows, sample by sample.

    For logged Jacobians J (N, 6, n) and the logged position- and force-driven joint
    velocities (the diagnostics' ``qdot_x``, ``qdot_n``), returns per sample:
    ``cartesian_dot`` = (S_x J qdot_x) . (S_x J qdot_n), which is eq. 32 for
    Fisher-Mujtaba and eq. 34 for the null-space split; ``cartesian_cos``, the same
    divided by both norms (0 where either vanishes); ``joint_dot`` = qdot_x . qdot_n
    (eq. 35); ``crosstalk_rows`` = S_x J qdot_n (N, len(position_axes)), the velocity of
    each position row that the force loop causes, and ``crosstalk``, its norm.
    """
    S = np.asarray(position_axes, dtype=int)
    Jx = J[:, S, :]
    a = np.einsum("kij,kj->ki", Jx, qdot_x)
    b = np.einsum("kij,kj->ki", Jx, qdot_n)
    dot = np.einsum("ki,ki->k", a, b)
    norms = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    cos = np.divide(dot, norms, out=np.zeros_like(dot), where=norms > 1e-300)
    return {
        "cartesian_dot": dot,
        "cartesian_cos": cos,
        "joint_dot": np.einsum("ki,ki->k", qdot_x, qdot_n),
        "crosstalk_rows": b,
        "crosstalk": np.linalg.norm(b, axis=1),
    }


def split_coupling(
    J: np.ndarray,
    position_axes: Sequence[int],
    force_directions: Sequence[Sequence[float]],
    qdot_x: np.ndarray,
    qdot_n: np.ndarray,
) -> dict[str, np.ndarray]:
    """Eq. 32 against eq. 34/35 on the same configurations and the same velocities.

    From a null-space (position priority) run's logged Jacobians J (N, 6, n) and joint
    velocities, recovers the position-driven Cartesian velocity xdot_x = S_x J qdot_x and
    the force-driven one xdot_f (qdot_n = N_x J_p^T D^T xdot_f, solved through
    G = D J_p N_x J_p^T D^T; exact for the diagonal and the full coupling), then
    evaluates with ``ns_drake.control.projections`` what each split would do with them:
    ``eq32`` (Fisher-Mujtaba, S_f J = D J_p), ``eq34`` and ``eq35`` (null space), each
    divided by the norms of the two addends without the projection (|xdot_x| times
    |S_x J J_p^T D^T xdot_f| for the Cartesian ones, |J_x^# xdot_x| |J_p^T D^T xdot_f| for
    eq. 35), so they read as cosines; 0 where an addend vanishes.
    """
    S = list(position_axes)
    D = np.atleast_2d(np.asarray(force_directions, dtype=float))
    S_x = proj.selection_matrix(S)
    S_f = np.hstack([np.zeros((D.shape[0], 3)), D])
    out = {key: np.zeros(len(J)) for key in ("eq32", "eq34", "eq35")}
    for i, (Ji, qx, qn) in enumerate(zip(J, qdot_x, qdot_n, strict=True)):
        Jx = S_x @ Ji
        JpD = Ji[3:].T @ D.T
        N_x = proj.null_space_projector(Jx)
        G = JpD.T @ N_x @ JpD
        xdot_f = np.linalg.lstsq(G, JpD.T @ qn, rcond=None)[0]
        xdot_x = Jx @ qx
        xdot_f6 = S_f.T @ xdot_f  # J^T xdot_f6 = J_p^T D^T xdot_f
        ref = np.linalg.norm(xdot_x) * np.linalg.norm(Jx @ (JpD @ xdot_f))
        if ref > 1e-300:
            out["eq32"][i] = proj.fisher_mujtaba_coupling(Ji, S_x, S_f, xdot_x, xdot_f) / ref
            out["eq34"][i] = proj.null_space_cartesian_coupling(Ji, S_x, xdot_x, xdot_f6) / ref
        ref_q = np.linalg.norm(proj.pinv(Jx) @ xdot_x) * np.linalg.norm(JpD @ xdot_f)
        if ref_q > 1e-300:
            out["eq35"][i] = proj.null_space_joint_coupling(Ji, S_x, xdot_x, xdot_f6) / ref_q
    return out

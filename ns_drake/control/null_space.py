"""Null-space divided compliant control (Wilhelm et al. 2019, eq. 15-25 and 33-37).

One LeafSystem serves both of the paper's controllers, since the contact controller is the
multi-force controller with a single force axis:

* **contact control** (eq. 15-19): the position task holds the attitude and follows two
  translations in the plane of an unknown surface (five task rows; on a 6-DOF arm this
  leaves exactly a one-dimensional null space, the paper's "virtual redundancy"), and the
  normal force is regulated in that null space;
* **multi-force control** (eq. 20-25): the position task is the knee's three rotations
  (flexion follows a trajectory, the other two are held: the paper's "any attitude
  control"), and three force axes are regulated in the remaining three-dimensional null
  space, each with its own kinematic flexibility k_i (eq. 22) and its own PT2 (eq. 23);
* **priority** ``position`` (eq. 18/33): forces act through N_x, so they never disturb the
  position task; ``force`` (eq. 36-37): the position task is filtered by N_f instead.

The task is written in a task frame K fixed in world (e.g. the plateau's frame, z along
its normal): spatial velocities are [w; v] in K and rows of that 6-vector are selected
for the position task. A force axis is a unit "push" direction d_i in K; the force on it
is f_i = d_i . F, F being the force the tool applies to the environment (what the
station's F/T sensor reports). Moving the tool along d_i increases f_i, so with the
environment's stiffness c the law of eq. 19 reads, per axis,

    xdot_f,i = (fdot_d,i + 2d/T df_i + 1/T^2 int df_i - c xdot_pt,i) / (c k_i)
    qdot     = J_x^# xdot_t + N_x J_p^T D xdot_f,

which is the paper's eq. 19 with its force direction n_f = -d (force *on* the tool) and
the two minus signs of eq. 18/19 absorbed. k_i = d_i^T J_p N_x J_p^T d_i (eq. 10/22) and
xdot_pt,i = d_i^T J_p J_x^# xdot_t is the main task's motion along d_i, which the null
space cancels.

Guards (all stated in the diagnostics): k_i is floored at ``k_n_min``; an axis whose
desired and measured force are both below ``contact_threshold_n`` is faded out smoothly
(eq. 25); while an axis's measured force is below the threshold (not in contact yet) its
integral is frozen and its approach speed capped; joint speeds are scaled down together
to a fraction of the joint limits, so the direction of motion is kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from ns_drake._jit import jit
from ns_drake.control import projections as proj
from ns_drake.control.base import (
    P_KMIN,
    ControlGains,
    TaskSpaceController,
    finish,
    force_demand,
    jacobian_in_task_frame,
    task_velocity,
    write_diagnostics,
)

# The null-space controllers use exactly the shared gains.
NullSpaceGains = ControlGains


@jit
def null_space_step(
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
    force_priority,
    full_coupling,
    out_cmd,
    out_force,
    out_diag,
):
    """One update of eq. 15-25 (position priority) or eq. 36-37 (force priority)."""
    n = J_W.shape[1]
    m = D.shape[0]
    J = jacobian_in_task_frame(J_W, R_KW)
    xdot_task, e = task_velocity(R_WT, p_WT, R_W0, x_d, xdot_d, R_KW, R_WK, p_WK, P)
    J_x = np.ascontiguousarray(J[S_idx])  # eq. 17: S_x J
    xdot_t = xdot_task[S_idx]
    J_x_pinv = proj.pinv(J_x)
    qdot_x = J_x_pinv @ xdot_t
    JpD = np.ascontiguousarray(J[3:].T) @ np.ascontiguousarray(D.T)  # n x m: J_p^T d_i

    f_meas = D @ (R_KW @ f_W)
    f_filt, df, integral, weight, v_des = force_demand(
        f_meas, fstate[:m], fstate[m : 2 * m], f_d, fdot_d, P
    )
    if not force_priority:
        NJ = proj._null_space(J_x, J_x_pinv) @ JpD  # N_x J_p^T d_i (eq. 18/21)
    else:
        # eq. 36-37: forces in the main task through (S_f J)^T, position through N_f.
        J_f = np.ascontiguousarray(JpD.T)
        qdot_x = proj._null_space(J_f, proj.pinv(J_f)) @ qdot_x
        NJ = JpD
    # G_ij = d_i^T J_p N J_p^T d_j; its diagonal holds the k_i of eq. 10/22.
    G = JpD.T @ NJ
    k = np.maximum(np.diag(G).copy(), P[P_KMIN])
    xdot_pt = JpD.T @ qdot_x  # the main task's motion along each d_i (~0, force priority)
    demand = weight * (v_des - xdot_pt)
    if full_coupling and m > 1:
        # Beyond the paper: solve the axes together, so that the null-space motion meant
        # for one axis does not move the tool along another (G's off-diagonal terms).
        xdot_f = np.linalg.solve(G + P[P_KMIN] * np.eye(m), demand)
    else:
        xdot_f = demand / k  # eq. 19/23: each axis on its own k_i
    qdot_n = NJ @ xdot_f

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


class NullSpaceController(TaskSpaceController):
    """Null-space divided compliant controller on joint-velocity level.

    .. pydrake_system::

        name: NullSpaceController
        input_ports:
        - robot_state
        - wrench_measured
        - x_desired
        - xdot_desired
        - f_desired
        - fdot_desired
        - stop (optional)
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    Ports as ``ns_drake.control.base.TaskSpaceController``: ``wrench_measured`` is the
    tool-on-environment wrench [f; tau] in world, ``x_desired`` = [theta; p] and
    ``xdot_desired`` = [w; v] in the task frame K, one ``f_desired``/``fdot_desired``
    value per force axis; ``desired_state`` = [q_command; qdot_command] for the station's
    ``rx90b.desired_state``, from discrete state at ``rate_hz``.
    """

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
        priority: str = "position",
        rate_hz: float = 4000.0,
        coupling: str = "diagonal",
        max_force_n: float = np.inf,
        stop_ramp_s: float = 0.05,
    ) -> None:
        """
        Args:
            plant: a finalized plant containing the robot (a private context is made).
            robot: the robot model instance; its positions are set from ``robot_state``.
            tcp_frame: the tool centre point frame (the contact point of eq. 16).
            X_WK: the task frame K in world.
            position_axes: rows of [w; v] in K under position control (S_x of eq. 17).
            force_directions: unit push directions d_i in K, one per force axis.
            gains: see ControlGains.
            priority: "position" (eq. 18/33) or "force" (eq. 36-37).
            rate_hz: update rate (the paper: 4 kHz).
            coupling: "diagonal" solves each force axis with its own k_i (eq. 22-23, the
                paper); "full" solves the force axes together through the matrix whose
                diagonal the k_i are, removing the cross-coupling between axes.
            max_force_n, stop_ramp_s: see TaskSpaceController.
        """
        if priority not in ("position", "force"):
            raise ValueError(f"priority must be 'position' or 'force', got {priority!r}")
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
        self._priority = priority
        self._coupling = coupling

    def _step(self, J_W, R_WT, p_WT, R_W0, x_d, xdot_d, f_W, f_d, fdot_d, cmd, fstate):
        null_space_step(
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
            self._v_max,
            self._q_lo,
            self._q_hi,
            self._priority == "force",
            self._coupling == "full",
            self._out_cmd,
            self._out_force,
            self._out_diag,
        )


__all__ = ["NullSpaceController", "NullSpaceGains", "null_space_step"]

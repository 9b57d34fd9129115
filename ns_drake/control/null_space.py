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
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import LeafSystem

from ns_drake.control import projections as proj


@dataclass(frozen=True)
class NullSpaceGains:
    """The paper's few parameters plus the guards; SI units."""

    c: float = 1.0e4  # PT2 stiffness [N/m] (eq. 19).
    d: float = 1.2  # PT2 damping [-].
    T: float = 0.16  # PT2 time constant [s].
    force_filter_s: float = 0.04  # PT1 time constant of the measured force [s].
    position_gain: float = 20.0  # Closed-loop task feedback [1/s].
    orientation_gain: float = 20.0  # [1/s].
    k_n_min: float = 1e-4  # Floor on k_i [m^2/rad^2 scale].
    integral_limit_ns: float = 200.0  # Anti-windup clamp [N s].
    contact_threshold_n: float = 2.0  # eq. 25 threshold [N].
    approach_speed_m_s: float = 0.01  # Speed cap along an axis out of contact [m/s].
    null_space_filter_s: float = 0.0  # PT1 on the force-driven joint velocity [s].
    joint_speed_fraction: float = 0.5  # Of the joint speed limits.

    @staticmethod
    def from_config(config) -> NullSpaceGains:
        """From a ``ns_drake.scenario.ControllerConfig``."""
        return NullSpaceGains(
            c=config.c,
            d=config.d,
            T=config.T,
            force_filter_s=config.force_filter_s,
            position_gain=config.position_gain,
            orientation_gain=config.orientation_gain,
            k_n_min=config.k_n_min,
            integral_limit_ns=config.integral_limit_ns,
            contact_threshold_n=config.contact_threshold_n,
            approach_speed_m_s=config.approach_speed_m_s,
            null_space_filter_s=config.null_space_filter_s,
            joint_speed_fraction=config.joint_speed_fraction,
        )


def _skew_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (axis * angle), exact for angles below pi."""
    c = np.clip((np.trace(R) - 1.0) * 0.5, -1.0, 1.0)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = np.arccos(c)
    s = np.sin(angle)
    return w if s < 1e-9 else w * (angle / s)


def _exp(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    angle = float(np.linalg.norm(theta))
    if angle < 1e-12:
        return np.eye(3)
    k = theta / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


class NullSpaceController(LeafSystem):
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
        output_ports:
        - desired_state
        - q_command
        - qdot_command
        - diagnostics

    ``robot_state`` is [q; v] of the robot model instance. ``wrench_measured`` is the
    6-vector [f; tau] the tool applies to the environment, expressed in world (the
    station's ``ft_sensor.wrench_world``). ``x_desired`` is [theta; p] in the task frame K:
    theta a rotation vector of the tool relative to its attitude at initialization, p the
    TCP position; ``xdot_desired`` is [w; v] in K. ``f_desired``/``fdot_desired`` hold one
    value per force axis. ``desired_state`` = [q_command; qdot_command] feeds the station's
    ``rx90b.desired_state``; all outputs come from discrete state updated at ``rate_hz``
    (no direct feedthrough). ``diagnostics`` is laid out as ``diagnostics_layout()``.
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
        gains: NullSpaceGains,
        priority: str = "position",
        rate_hz: float = 4000.0,
    ) -> None:
        """
        Args:
            plant: a finalized plant containing the robot (a private context is made).
            robot: the robot model instance; its positions are set from ``robot_state``.
            tcp_frame: the tool centre point frame (the contact point of eq. 16).
            X_WK: the task frame K in world.
            position_axes: rows of [w; v] in K under position control (S_x of eq. 17).
            force_directions: unit push directions d_i in K, one per force axis.
            gains: see NullSpaceGains.
            priority: "position" (eq. 18/33) or "force" (eq. 36-37).
            rate_hz: update rate (the paper: 4 kHz).
        """
        super().__init__()
        if priority not in ("position", "force"):
            raise ValueError(f"priority must be 'position' or 'force', got {priority!r}")
        self._plant = plant
        self._robot = robot
        self._tcp = tcp_frame
        self._world = plant.world_frame()
        self._context = plant.CreateDefaultContext()
        self._nq = plant.num_positions(robot)
        self._nv = plant.num_velocities(robot)
        # Columns of the plant's full Jacobian that belong to the robot.
        self._vcols = (
            np.arange(self._nv) + plant.get_joint(plant.GetJointIndices(robot)[0]).velocity_start()
        )
        self._R_KW = X_WK.rotation().inverse().matrix()
        self._X_WK = X_WK
        self._S_x = proj.selection_matrix(position_axes, 6)
        D = np.atleast_2d(np.asarray(force_directions, dtype=float))
        self._D = D / np.linalg.norm(D, axis=1, keepdims=True)  # m_f x 3, rows d_i.
        self._mf = self._D.shape[0]
        self._gains = gains
        self._priority = priority
        self._h = 1.0 / rate_hz
        self._alpha_f = (
            1.0 if gains.force_filter_s <= 0 else 1.0 - np.exp(-self._h / gains.force_filter_s)
        )
        self._alpha_n = (
            1.0
            if gains.null_space_filter_s <= 0
            else 1.0 - np.exp(-self._h / gains.null_space_filter_s)
        )
        self._v_max = gains.joint_speed_fraction * plant.GetVelocityUpperLimits()[self._vcols]
        self._q_lo = plant.GetPositionLowerLimits()[self._vcols]
        self._q_hi = plant.GetPositionUpperLimits()[self._vcols]

        n, mf = self._nv, self._mf
        self._state_port = self.DeclareVectorInputPort("robot_state", self._nq + self._nv)
        self._wrench_port = self.DeclareVectorInputPort("wrench_measured", 6)
        self._x_port = self.DeclareVectorInputPort("x_desired", 6)
        self._xdot_port = self.DeclareVectorInputPort("xdot_desired", 6)
        self._f_port = self.DeclareVectorInputPort("f_desired", mf)
        self._fdot_port = self.DeclareVectorInputPort("fdot_desired", mf)

        self._cmd = self.DeclareDiscreteState(2 * n)  # [q_cmd; qdot_cmd]
        # [f_filtered; integral of df; qdot_n filtered]
        self._force = self.DeclareDiscreteState(2 * mf + n)
        self._attitude = self.DeclareDiscreteState(9)  # R_W0, the attitude at start.
        self._layout = self._make_layout()
        self._diag = self.DeclareDiscreteState(self._layout["size"])
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)

        self._desired_state_port = self.DeclareStateOutputPort("desired_state", self._cmd)
        self._q_port = self.DeclareVectorOutputPort(
            "q_command",
            n,
            lambda c, out: out.SetFromVector(self._cmd_value(c)[:n]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._qdot_port = self.DeclareVectorOutputPort(
            "qdot_command",
            n,
            lambda c, out: out.SetFromVector(self._cmd_value(c)[n:]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._diag_port = self.DeclareStateOutputPort("diagnostics", self._diag)

    # ---------------------------------------------------------------- layout and ports

    def _make_layout(self) -> dict:
        mf, n = self._mf, self._nv
        sizes = [
            ("f_measured", mf),
            ("f_error", mf),
            ("f_integral", mf),
            ("k_n", mf),
            ("xdot_pt", mf),
            ("axis_weight", mf),
            ("task_error", 6),
            ("qdot_x", n),
            ("qdot_n", n),
            ("speed_scale", 1),
        ]
        layout, start = {}, 0
        for name, size in sizes:
            layout[name] = slice(start, start + size)
            start += size
        layout["size"] = start
        return layout

    def diagnostics_layout(self) -> dict[str, slice]:
        """Slices of the ``diagnostics`` vector by name (``size`` is its length).

        f_measured, f_error, f_integral, k_n, xdot_pt, axis_weight: per force axis;
        task_error: [rotation error; position error] in K (6); qdot_x, qdot_n: the
        position- and force-driven joint velocities (eq. 35 is their dot product);
        speed_scale: the factor (<= 1) the joint speed limit applied.
        """
        return dict(self._layout)

    def _cmd_value(self, context) -> np.ndarray:
        return context.get_discrete_state(self._cmd).get_value()

    def get_robot_state_input_port(self):
        return self._state_port

    def get_wrench_measured_input_port(self):
        return self._wrench_port

    def get_x_desired_input_port(self):
        return self._x_port

    def get_xdot_desired_input_port(self):
        return self._xdot_port

    def get_f_desired_input_port(self):
        return self._f_port

    def get_fdot_desired_input_port(self):
        return self._fdot_port

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_q_command_output_port(self):
        return self._q_port

    def get_qdot_command_output_port(self):
        return self._qdot_port

    def get_diagnostics_output_port(self):
        return self._diag_port

    # ---------------------------------------------------------------- kinematics

    def _kinematics(self, q: np.ndarray):
        """TCP pose and the Jacobian [w; v] in K, robot columns only."""
        self._plant.SetPositions(self._context, self._robot, q)
        X_WT = self._tcp.CalcPoseInWorld(self._context)
        J_W = self._plant.CalcJacobianSpatialVelocity(
            self._context,
            JacobianWrtVariable.kV,
            self._tcp,
            np.zeros(3),
            self._world,
            self._world,
        )[:, self._vcols]
        J_K = np.vstack((self._R_KW @ J_W[:3], self._R_KW @ J_W[3:]))
        return X_WT, J_K

    def _measured_forces(self, context) -> np.ndarray:
        f_W = self._wrench_port.Eval(context)[:3]
        return self._D @ (self._R_KW @ f_W)

    # ---------------------------------------------------------------- events

    def _initialize(self, context, state) -> None:
        x = self._state_port.Eval(context)
        q = x[: self._nq]
        X_WT, _ = self._kinematics(q)
        state.get_mutable_vector(self._cmd).SetFromVector(np.r_[q, np.zeros(self._nv)])
        force = np.zeros(2 * self._mf + self._nv)
        if self._wrench_port.HasValue(context):
            force[: self._mf] = self._measured_forces(context)
        state.get_mutable_vector(self._force).SetFromVector(force)
        state.get_mutable_vector(self._attitude).SetFromVector(X_WT.rotation().matrix().ravel())

    def _update(self, context, state) -> None:
        g, mf, n = self._gains, self._mf, self._nv
        x = self._state_port.Eval(context)
        q = x[: self._nq]
        X_WT, J = self._kinematics(q)
        cmd = self._cmd_value(context)
        fstate = context.get_discrete_state(self._force).get_value()
        R_W0 = context.get_discrete_state(self._attitude).get_value().reshape(3, 3)

        # Position task (eq. 17): feedback on the pose measured from the joints.
        x_d = self._x_port.Eval(context)
        xdot_d = self._xdot_port.Eval(context)
        R_WT = X_WT.rotation().matrix()
        R_Wd = _exp(self._X_WK.rotation().matrix() @ x_d[:3]) @ R_W0
        e_rot = self._R_KW @ _skew_log(R_Wd @ R_WT.T)
        e_pos = x_d[3:] - self._X_WK.inverse().multiply(X_WT.translation())
        xdot_task = xdot_d + np.r_[g.orientation_gain * e_rot, g.position_gain * e_pos]
        xdot_t = self._S_x @ xdot_task

        J_x = self._S_x @ J
        J_x_pinv = proj.pinv(J_x)
        qdot_x = J_x_pinv @ xdot_t
        J_p = J[3:]  # Translational Jacobian at the TCP in K.
        JpD = J_p.T @ self._D.T  # n x m_f, columns J_p^T d_i.

        # Force task: PT1 filter, error, integral (eq. 15-16).
        f_meas = self._measured_forces(context)
        f_filt = fstate[:mf] + self._alpha_f * (f_meas - fstate[:mf])
        f_d = self._f_port.Eval(context)
        fdot_d = self._fdot_port.Eval(context)
        df = f_d - f_filt
        in_contact = f_filt >= g.contact_threshold_n
        integral = np.where(in_contact, fstate[mf : 2 * mf] + self._h * df, fstate[mf : 2 * mf])
        integral = np.clip(integral, -g.integral_limit_ns, g.integral_limit_ns)
        # eq. 25: an axis with nothing to do (desired and measured force both below the
        # threshold) fades out smoothly instead of switching.
        level = np.maximum(np.abs(f_d), np.abs(f_filt)) / max(g.contact_threshold_n, 1e-9)
        s = np.clip(level, 0.0, 1.0)
        weight = s * s * (3.0 - 2.0 * s)
        # The force rate the PT2 target dynamics ask for, as a velocity along d_i (eq. 16).
        v_des = (fdot_d + (2.0 * g.d / g.T) * df + integral / (g.T * g.T)) / g.c
        v_des = np.where(
            in_contact, v_des, np.clip(v_des, -g.approach_speed_m_s, g.approach_speed_m_s)
        )

        if self._priority == "position":
            N_x = proj.null_space_projector(J_x, J_x_pinv)
            NJ = N_x @ JpD
            k = np.maximum(np.einsum("ij,ij->j", JpD, NJ), g.k_n_min)  # eq. 10/22
            xdot_pt = JpD.T @ qdot_x  # main task's motion along each d_i
            xdot_f = weight * (v_des - xdot_pt) / k  # eq. 19/23
            qdot_n = NJ @ xdot_f  # eq. 18/21
        else:
            # eq. 36-37: forces in the main task through (S_f J)^T, position through N_f.
            J_f = self._D @ J_p
            N_f = proj.null_space_projector(J_f)
            qdot_x = N_f @ qdot_x
            k = np.maximum(np.einsum("ij,ij->j", JpD, JpD), g.k_n_min)
            xdot_pt = JpD.T @ qdot_x  # ~0: N_f removes the position task's force motion
            xdot_f = weight * (v_des - xdot_pt) / k
            qdot_n = JpD @ xdot_f
        qdot_n_f = fstate[2 * mf :] + self._alpha_n * (qdot_n - fstate[2 * mf :])

        qdot = qdot_x + qdot_n_f
        scale = min(1.0, 1.0 / max(np.max(np.abs(qdot) / self._v_max), 1e-300))
        qdot = qdot * scale
        q_cmd = np.clip(cmd[:n] + self._h * qdot, self._q_lo, self._q_hi)

        state.get_mutable_vector(self._cmd).SetFromVector(np.r_[q_cmd, qdot])
        state.get_mutable_vector(self._force).SetFromVector(np.r_[f_filt, integral, qdot_n_f])
        L = self._layout
        diag = np.empty(L["size"])
        diag[L["f_measured"]] = f_filt
        diag[L["f_error"]] = df
        diag[L["f_integral"]] = integral
        diag[L["k_n"]] = k
        diag[L["xdot_pt"]] = xdot_pt
        diag[L["axis_weight"]] = weight
        diag[L["task_error"]] = np.r_[e_rot, e_pos]
        diag[L["qdot_x"]] = qdot_x
        diag[L["qdot_n"]] = qdot_n_f
        diag[L["speed_scale"]] = scale
        state.get_mutable_vector(self._diag).SetFromVector(diag)


__all__ = ["NullSpaceController", "NullSpaceGains"]

"""What every ns_drake controller shares: the port contract, the Context state, the
kinematics, the task error, the force filter and the PT2 force demand, the speed limits.

A controller is a ``TaskSpaceController`` subclass that supplies one compiled step
function (its control law). The base class declares the ports, keeps the command, filter
and integral states in the Context (discrete state, updated periodically at the control
rate), fills a private plant context from ``robot_state`` at every update and hands the
law plain arrays. The shared pieces of every law are the jitted functions below:
``task_velocity`` (closed-loop position/attitude task), ``force_demand`` (PT1 filter,
error, guarded integral, eq. 25 fade and the eq. 16 target dynamics as a velocity) and
``finish`` (null-space filter, joint speed scaling, integration to a position command).

The task is written in a task frame K fixed in world: spatial velocities are [w; v] in
K. A force axis is a unit push direction d_i in K; its force is f_i = d_i . F with F the
force the tool applies to the environment (the F/T sensor's ``wrench_world``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import LeafSystem

from ns_drake._jit import jit
from ns_drake.control import projections as proj


@dataclass(frozen=True)
class ControlGains:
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
    def from_config(config) -> ControlGains:
        """From a ``ns_drake.scenario.ControllerConfig``."""
        names = ControlGains.__dataclass_fields__
        return ControlGains(**{k: getattr(config, k) for k in names})


# Indices into the parameter vector the kernels take (one float array, cheap to pass).
P_C, P_D, P_T, P_ALPHA_F, P_ALPHA_N, P_KP, P_KO, P_KMIN, P_ILIM, P_THRESH, P_VAPP, P_H = range(12)


def pack_parameters(g: ControlGains, h: float) -> np.ndarray:
    def pt1(tau: float) -> float:
        return 1.0 if tau <= 0 else 1.0 - np.exp(-h / tau)

    return np.array(
        [
            g.c,
            g.d,
            g.T,
            pt1(g.force_filter_s),
            pt1(g.null_space_filter_s),
            g.position_gain,
            g.orientation_gain,
            g.k_n_min,
            g.integral_limit_ns,
            g.contact_threshold_n,
            g.approach_speed_m_s,
            h,
        ]
    )


# -------------------------------------------------------------------- compiled pieces


@jit
def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (axis * angle), exact for angles below pi."""
    c = min(max((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) * 0.5, -1.0), 1.0)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = np.arccos(c)
    s = np.sin(angle)
    if s < 1e-9:
        return w
    return w * (angle / s)


@jit
def rotation_exp(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    angle = np.sqrt(theta[0] ** 2 + theta[1] ** 2 + theta[2] ** 2)
    if angle < 1e-12:
        return np.eye(3)
    k = theta / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@jit
def jacobian_in_task_frame(J_W: np.ndarray, R_KW: np.ndarray) -> np.ndarray:
    J = np.empty_like(J_W)
    J[:3] = R_KW @ J_W[:3]
    J[3:] = R_KW @ J_W[3:]
    return J


@jit
def task_velocity(R_WT, p_WT, R_W0, x_d, xdot_d, R_KW, R_WK, p_WK, P):
    """Closed-loop task velocity [w; v] in K and the task error [rotation; position].

    x_d = [theta; p]: theta rotates the start attitude R_W0 (in K), p the TCP in K.
    """
    R_Wd = rotation_exp(R_WK @ x_d[:3]) @ R_W0
    e = np.empty(6)
    e[:3] = R_KW @ rotation_log(R_Wd @ R_WT.T)
    e[3:] = x_d[3:] - R_KW @ (p_WT - p_WK)
    xdot = xdot_d.copy()
    xdot[:3] += P[P_KO] * e[:3]
    xdot[3:] += P[P_KP] * e[3:]
    return xdot, e


@jit
def force_demand(f_meas, f_prev, i_prev, f_d, fdot_d, P):
    """The force loop shared by the laws: returns (f_filt, df, integral, weight, v_des).

    PT1 filter of the measured force, error (eq. 15), integral (Context state, frozen out
    of contact and clamped), the eq. 25 fade of an axis with nothing to do (desired and
    measured force both below the threshold), and the eq. 16 target dynamics expressed
    as the velocity along d_i that a spring of stiffness c needs (v_des = fdot / c),
    capped at the approach speed while an axis is out of contact.
    """
    f_filt = f_prev + P[P_ALPHA_F] * (f_meas - f_prev)
    df = f_d - f_filt
    # |f|: a shear axis (knee) may carry either sign; a push axis reads ~0 out of contact.
    in_contact = np.abs(f_filt) >= P[P_THRESH]
    integral = np.where(in_contact, i_prev + P[P_H] * df, i_prev)
    integral = np.minimum(np.maximum(integral, -P[P_ILIM]), P[P_ILIM])
    level = np.maximum(np.abs(f_d), np.abs(f_filt)) / max(P[P_THRESH], 1e-9)
    s = np.minimum(np.maximum(level, 0.0), 1.0)
    weight = s * s * (3.0 - 2.0 * s)
    T = P[P_T]
    v_des = (fdot_d + (2.0 * P[P_D] / T) * df + integral / (T * T)) / P[P_C]
    v_cap = np.minimum(np.maximum(v_des, -P[P_VAPP]), P[P_VAPP])
    v_des = np.where(in_contact, v_des, v_cap)
    return f_filt, df, integral, weight, v_des


@jit
def finish(qdot_x, qdot_n, qn_prev, q_prev, v_max, q_lo, q_hi, P):
    """Filters the force-driven part, scales to the speed limits, integrates.

    Returns (q_cmd, qdot, qdot_n_filtered, scale). All joints are scaled together, so the
    direction of motion (and with it the decoupling) is kept.
    """
    qdot_n_f = qn_prev + P[P_ALPHA_N] * (qdot_n - qn_prev)
    qdot = qdot_x + qdot_n_f
    worst = np.max(np.abs(qdot) / v_max)
    scale = 1.0 if worst <= 1.0 else 1.0 / worst
    qdot = qdot * scale
    q_cmd = np.minimum(np.maximum(q_prev + P[P_H] * qdot, q_lo), q_hi)
    return q_cmd, qdot, qdot_n_f, scale


@jit
def write_diagnostics(out, f_filt, df, integral, k, xdot_pt, weight, e, qdot_x, qdot_n, scale):
    """Fills the diagnostics vector in the layout of ``TaskSpaceController``."""
    m, n = f_filt.shape[0], qdot_x.shape[0]
    out[0:m] = f_filt
    out[m : 2 * m] = df
    out[2 * m : 3 * m] = integral
    out[3 * m : 4 * m] = k
    out[4 * m : 5 * m] = xdot_pt
    out[5 * m : 6 * m] = weight
    out[6 * m : 6 * m + 6] = e
    out[6 * m + 6 : 6 * m + 6 + n] = qdot_x
    out[6 * m + 6 + n : 6 * m + 6 + 2 * n] = qdot_n
    out[6 * m + 6 + 2 * n] = scale


# -------------------------------------------------------------------- the LeafSystem


class TaskSpaceController(LeafSystem):
    """Base of the ns_drake controllers: ports, state and kinematics (see module doc).

    .. pydrake_system::

        name: TaskSpaceController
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

    ``robot_state`` is [q; v] of the robot model instance. ``wrench_measured`` is the
    6-vector [f; tau] the tool applies to the environment, expressed in world (the
    station's ``ft_sensor.wrench_world``). ``x_desired`` is [theta; p] in the task frame K:
    theta a rotation vector of the tool relative to its attitude at initialization, p the
    TCP position; ``xdot_desired`` is [w; v] in K. ``f_desired``/``fdot_desired`` hold one
    value per force axis (saturated to ``max_force_n``). ``stop`` (optional, e.g. a
    SafetyMonitor's) > 0.5 latches a safe stop; so does a non-finite state or wrench.
    ``desired_state`` = [q_command; qdot_command] feeds the station's
    ``rx90b.desired_state``; all outputs come from discrete state updated at ``rate_hz``
    (no direct feedthrough). ``diagnostics`` is laid out as ``diagnostics_layout()``.

    Subclasses implement ``_step`` (their control law) on plain arrays.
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
        rate_hz: float = 4000.0,
        extra_state: int = 0,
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
            rate_hz: update rate (the paper: 4 kHz).
            extra_state: size of a law's own state, appended to the force state.
            max_force_n: desired forces are saturated to this (protects a specimen even
                when a task asks for more).
            stop_ramp_s: on a stop (the ``stop`` input, or a non-finite input), the joint
                velocity command ramps linearly to zero over this time while the
                position command integrates it, i.e. the arm comes to rest smoothly.
        """
        super().__init__()
        self._plant = plant
        self._robot = robot
        self._tcp = tcp_frame
        self._world = plant.world_frame()
        self._context = plant.CreateDefaultContext()
        self._nq = plant.num_positions(robot)
        self._nv = plant.num_velocities(robot)
        first = plant.get_joint(plant.GetJointIndices(robot)[0]).velocity_start()
        self._vcols = np.arange(self._nv) + first  # The robot's columns of the Jacobian.
        self._X_WK = X_WK
        self._R_KW = np.ascontiguousarray(X_WK.rotation().inverse().matrix())
        self._R_WK = np.ascontiguousarray(X_WK.rotation().matrix())
        self._p_WK = np.array(X_WK.translation())
        self._position_axes = np.array(position_axes, dtype=np.int64)
        self._S_x = proj.selection_matrix(position_axes, 6)
        D = np.atleast_2d(np.asarray(force_directions, dtype=float))
        self._D = np.ascontiguousarray(D / np.linalg.norm(D, axis=1, keepdims=True))
        self._mf = self._D.shape[0]
        self._gains = gains
        self._h = 1.0 / rate_hz
        self._P = pack_parameters(gains, self._h)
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
        self._stop_port = self.DeclareVectorInputPort("stop", 1)  # optional
        self._f_limit = float(max_force_n)
        self._stop_ramp_s = float(stop_ramp_s)

        self._cmd = self.DeclareDiscreteState(2 * n)  # [q_cmd; qdot_cmd]
        # [f_filtered (m); integral of df (m); qdot_n filtered (n); the law's own state]
        self._force = self.DeclareDiscreteState(2 * mf + n + extra_state)
        self._attitude = self.DeclareDiscreteState(9)  # R_W0, the attitude at start.
        self._stop_state = self.DeclareDiscreteState(2 + n)  # [stopped, t_stop, qdot_stop]
        self._layout = self._make_layout()
        self._diag = self.DeclareDiscreteState(self._layout["size"])
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        # Buffers the compiled law writes into (copied into the Context right after).
        self._out_cmd = np.zeros(2 * n)
        self._out_force = np.zeros(2 * mf + n + extra_state)
        self._out_diag = np.zeros(self._layout["size"])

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

        f_measured (PT1-filtered), f_error, f_integral, k_n, xdot_pt, axis_weight: per
        force axis; task_error: [rotation error; position error] in K (6); qdot_x, qdot_n:
        the position- and force-driven joint velocities (eq. 35 is their dot product);
        speed_scale: the factor (<= 1) the joint speed limit applied.
        """
        return dict(self._layout)

    @property
    def num_force_axes(self) -> int:
        return self._mf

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

    def get_stop_input_port(self):
        return self._stop_port

    def is_stopped(self, context) -> bool:
        """Whether this controller's safe stop has been latched."""
        return context.get_discrete_state(self._stop_state).get_value()[0] > 0

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_q_command_output_port(self):
        return self._q_port

    def get_qdot_command_output_port(self):
        return self._qdot_port

    def get_diagnostics_output_port(self):
        return self._diag_port

    # ---------------------------------------------------------------- events

    def _kinematics(self, q: np.ndarray):
        """TCP rotation, position and spatial Jacobian [w; v] in world (robot columns)."""
        self._plant.SetPositions(self._context, self._robot, q)
        X_WT = self._tcp.CalcPoseInWorld(self._context)
        J_W = self._plant.CalcJacobianSpatialVelocity(
            self._context,
            JacobianWrtVariable.kV,
            self._tcp,
            np.zeros(3),
            self._world,
            self._world,
        )
        if J_W.shape[1] != self._nv:
            J_W = J_W[:, self._vcols]
        return (
            np.ascontiguousarray(X_WT.rotation().matrix()),
            np.array(X_WT.translation()),
            np.ascontiguousarray(J_W),
        )

    def _initialize(self, context, state) -> None:
        q = self._state_port.Eval(context)[: self._nq]
        R_WT, _, _ = self._kinematics(q)
        state.get_mutable_vector(self._cmd).SetFromVector(np.r_[q, np.zeros(self._nv)])
        force = np.zeros(state.get_vector(self._force).size())
        if self._wrench_port.HasValue(context):
            f_W = self._wrench_port.Eval(context)[:3]
            force[: self._mf] = self._D @ (self._R_KW @ f_W)
        state.get_mutable_vector(self._force).SetFromVector(force)
        state.get_mutable_vector(self._attitude).SetFromVector(R_WT.ravel())

    def _update(self, context, state) -> None:
        x = self._state_port.Eval(context)
        f_W = self._wrench_port.Eval(context)[:3].copy()
        stopped = context.get_discrete_state(self._stop_state).get_value()
        stop_asked = self._stop_port.HasValue(context) and self._stop_port.Eval(context)[0] > 0.5
        finite = np.all(np.isfinite(x)) and np.all(np.isfinite(f_W))
        if stopped[0] > 0 or stop_asked or not finite:
            self._safe_stop(context, state, stopped)
            return
        R_WT, p_WT, J_W = self._kinematics(x[: self._nq])
        f_d = np.minimum(self._f_port.Eval(context), self._f_limit)
        self._step(
            J_W,
            R_WT,
            p_WT,
            context.get_discrete_state(self._attitude).get_value().reshape(3, 3),
            self._x_port.Eval(context),
            self._xdot_port.Eval(context),
            f_W,
            f_d,
            self._fdot_port.Eval(context),
            self._cmd_value(context),
            context.get_discrete_state(self._force).get_value(),
        )
        state.get_mutable_vector(self._cmd).SetFromVector(self._out_cmd)
        state.get_mutable_vector(self._force).SetFromVector(self._out_force)
        state.get_mutable_vector(self._diag).SetFromVector(self._out_diag)

    def _safe_stop(self, context, state, stopped: np.ndarray) -> None:
        """Holds the command: the velocity ramps to zero, the position integrates it."""
        n, t = self._nv, context.get_time()
        cmd = self._cmd_value(context)
        if stopped[0] <= 0:
            stopped = np.r_[1.0, t, cmd[n:]]
            state.get_mutable_vector(self._stop_state).SetFromVector(stopped)
        ramp = max(0.0, 1.0 - (t - stopped[1]) / self._stop_ramp_s)
        qdot = stopped[2:] * ramp
        state.get_mutable_vector(self._cmd).SetFromVector(np.r_[cmd[:n] + self._h * qdot, qdot])

    def _step(self, J_W, R_WT, p_WT, R_W0, x_d, xdot_d, f_W, f_d, fdot_d, cmd, fstate):
        """The control law: fill ``self._out_cmd``, ``_out_force`` and ``_out_diag``."""
        raise NotImplementedError

"""The safety monitor: limits that protect a specimen and a run that never lies.

``SafetyMonitor`` samples the measured state and the F/T sensor and latches a stop at the
first violation of: force magnitude, force per axis, torque magnitude, joint position
margins, joint speed, TCP workspace (a sphere around the task frame's origin), sensor
validity (NaN, or a reading repeated for ``stuck_samples`` samples: a dropout; a real
sensor's noise never repeats exactly) and contact lost for longer than
``contact_loss_s`` once contact had been made. Its ``stop`` output goes to the
controller, which holds its command and ramps the joint velocity to zero within
``stop_ramp_s``; its ``status`` output and ``stop_reason()`` say why, and the run's
metrics.json carries that reason as ``status``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex
from pydrake.systems.framework import LeafSystem

from ns_drake._jit import jit
from ns_drake.config import SafetyConfig

# Reason codes of the status output; messages are made by ``stop_reason``.
OK, FORCE, FORCE_AXIS, TORQUE, JOINT_LIMIT, JOINT_SPEED, WORKSPACE, SENSOR_NAN = range(8)
SENSOR_DROPOUT, CONTACT_LOST, STATE_NAN = 8, 9, 10

# Discrete state layout.
_TRIPPED, _CODE, _T_TRIP, _VALUE, _CONTACT_SEEN, _T_CONTACT, _STUCK, _T_ONSET = range(8)
_LAST = 8  # 6 values: the previous wrench (dropout detection)
# Contact counts as made once it has lasted this long (a start-up transient does not).
CONTACT_CONFIRM_S = 0.05
# A run that stopped ends this long after the stop ramp (the servo's settling).
SETTLE_S = 0.1


class Limits(NamedTuple):
    """What the compiled checks read: the scenario's limits, fixed at construction."""

    nq: int  # The robot's positions come first in robot_state, its velocities after.
    max_force_n: float
    max_force_axis_n: float
    max_torque_nm: float
    q_lo: np.ndarray  # Joint limits moved inwards by joint_margin_deg.
    q_hi: np.ndarray
    v_max: np.ndarray  # Joint speed limits times max_joint_speed_fraction.
    p_WK: np.ndarray  # noqa: N815 (the workspace sphere's centre; monogram notation)
    workspace_radius_m: float
    stuck_samples: int
    contact_loss_s: float
    contact_threshold_n: float
    D_W: np.ndarray  # Push directions in world, (m, 3).


# The checks, compiled: one call per sample instead of a dozen numpy calls. Norms and
# products are computed as numpy does (sqrt of BLAS ddot for |.|; ddot for a single push
# direction, gemv for several), so a limit trips on the same sample with the same value.


@jit
def _norm(v: np.ndarray) -> float:
    """|v| as np.linalg.norm computes it for a vector: sqrt(v . v), the dot in BLAS."""
    return np.sqrt(np.dot(v, v))


@jit
def _all_finite(v: np.ndarray) -> bool:
    for e in v:
        if not np.isfinite(e):
            return False
    return True


@jit
def _first_index(mask: np.ndarray) -> int:
    """The first True entry's index, -1 for none."""
    for i in range(mask.shape[0]):
        if mask[i]:
            return i
    return -1


@jit
def limit_violation(L: Limits, x: np.ndarray, w: np.ndarray) -> tuple[int, float]:
    """The checks before the TCP pose is needed, in their order: NaN state, NaN sensor,
    force, force per axis, torque, joint position margins, joint speed. (code, value)."""
    if not _all_finite(x):
        return STATE_NAN, np.nan
    if not _all_finite(w):
        return SENSOR_NAN, np.nan
    f, tau = w[:3], w[3:]
    fn = _norm(f)
    if fn > L.max_force_n:
        return FORCE, fn
    fa = np.max(np.abs(f))
    if fa > L.max_force_axis_n:
        return FORCE_AXIS, fa
    tn = _norm(tau)
    if tn > L.max_torque_nm:
        return TORQUE, tn
    q, v = x[: L.nq], x[L.nq :]
    joint = _first_index((q < L.q_lo) | (q > L.q_hi))
    if joint >= 0:
        return JOINT_LIMIT, float(joint + 1)
    joint = _first_index(np.abs(v) > L.v_max)
    if joint >= 0:
        return JOINT_SPEED, float(joint + 1)
    return OK, 0.0


@jit
def sample_violation(
    L: Limits, t: float, w: np.ndarray, p_WT: np.ndarray, s: np.ndarray
) -> tuple[int, float]:
    """The checks after ``limit_violation``, in their order: workspace, dropout (a
    reading repeated), contact lost. Updates the dropout and contact records in ``s``
    (the monitor's state) as it goes. (code, value)."""
    r = _norm(p_WT - L.p_WK)
    if r > L.workspace_radius_m:
        return WORKSPACE, r
    stuck = s[_STUCK] + 1.0 if np.all(w == s[_LAST:]) else 0.0
    s[_STUCK] = stuck
    s[_LAST:] = w
    if stuck >= L.stuck_samples:
        return SENSOR_DROPOUT, stuck
    if L.contact_loss_s > 0:
        f = w[:3]
        if L.D_W.shape[0] == 1:
            along = np.dot(L.D_W[0], f)  # numpy's (1, 3) @ (3,) is this ddot
        else:
            along = np.max(L.D_W @ f)
        if along >= L.contact_threshold_n:
            if s[_T_ONSET] < 0:
                s[_T_ONSET] = t
            if t - s[_T_ONSET] >= CONTACT_CONFIRM_S:
                s[_CONTACT_SEEN], s[_T_CONTACT] = 1.0, t
        else:
            s[_T_ONSET] = -1.0
            if s[_CONTACT_SEEN] > 0 and t - s[_T_CONTACT] > L.contact_loss_s:
                return CONTACT_LOST, t - s[_T_CONTACT]
    return OK, 0.0


class SafetyMonitor(LeafSystem):
    """Latches a safe stop on the first violated limit.

    .. pydrake_system::

        name: SafetyMonitor
        input_ports:
        - robot_state
        - wrench_world
        output_ports:
        - stop
        - status

    ``robot_state`` is the robot's [q; v]; ``wrench_world`` the F/T sensor's
    tool-on-environment wrench [f; tau] in world. ``stop`` is 1 from the first violation
    on (latched), else 0. ``status`` = [tripped, reason code, time of the stop, the
    offending value]; ``stop_reason(context)`` renders it as a sentence.
    """

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        tcp_frame: Frame,
        X_WK: RigidTransform,
        force_directions: np.ndarray,
        config: SafetyConfig,
    ) -> None:
        """
        Args:
            plant: the station's plant (a private context is made for the TCP pose).
            robot: the robot model instance.
            tcp_frame: the tool centre point, kept inside the workspace sphere.
            X_WK: the task frame; its origin is the workspace sphere's centre.
            force_directions: push directions d_i in K; contact = some d_i . f above the
                contact threshold.
            config: the scenario's safety section (limits).
        """
        super().__init__()
        self._plant = plant
        self._robot = robot
        self._tcp = tcp_frame
        self._context = plant.CreateDefaultContext()
        self._nq = plant.num_positions(robot)
        self._nv = plant.num_velocities(robot)
        margin = np.radians(config.joint_margin_deg)
        self._q_lo = plant.GetPositionsFromArray(robot, plant.GetPositionLowerLimits()) + margin
        self._q_hi = plant.GetPositionsFromArray(robot, plant.GetPositionUpperLimits()) - margin
        v_limit = plant.GetVelocitiesFromArray(robot, plant.GetVelocityUpperLimits())
        self._v_max = config.max_joint_speed_fraction * v_limit
        self._p_WK = np.array(X_WK.translation())
        D = np.atleast_2d(np.asarray(force_directions, dtype=float))
        self._D_W = (X_WK.rotation().matrix() @ D.T).T  # push directions in world
        self._config = config
        self._period = 1.0 / config.rate_hz
        c = config
        self._limits = Limits(
            nq=self._nq,
            max_force_n=float(c.max_force_n),
            max_force_axis_n=float(c.max_force_axis_n),
            max_torque_nm=float(c.max_torque_nm),
            q_lo=np.ascontiguousarray(self._q_lo),
            q_hi=np.ascontiguousarray(self._q_hi),
            v_max=np.ascontiguousarray(self._v_max),
            p_WK=self._p_WK,
            workspace_radius_m=float(c.workspace_radius_m),
            stuck_samples=int(c.stuck_samples),
            contact_loss_s=float(c.contact_loss_s),
            contact_threshold_n=float(c.contact_threshold_n),
            D_W=np.ascontiguousarray(self._D_W),
        )

        self._state_port = self.DeclareVectorInputPort("robot_state", self._nq + self._nv)
        self._wrench_port = self.DeclareVectorInputPort("wrench_world", 6)
        initial = np.zeros(_LAST + 6)
        initial[_T_ONSET] = -1.0
        self._state = self.DeclareDiscreteState(initial)
        self._state_index = int(self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self._stop_port = self.DeclareVectorOutputPort(
            "stop",
            1,
            lambda c, out: out.SetAtIndex(0, self._value(c)[_TRIPPED]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._status_port = self.DeclareVectorOutputPort(
            "status",
            4,
            lambda c, out: out.SetFromVector(self._value(c)[:4]),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def get_stop_output_port(self):
        return self._stop_port

    def get_status_output_port(self):
        return self._status_port

    def _value(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def _check(self, t: float, x: np.ndarray, w: np.ndarray, s: np.ndarray) -> tuple[int, float]:
        """The first violated limit as (code, value), or (OK, 0); updates the dropout and
        contact records in ``s``."""
        code, value = limit_violation(self._limits, x, w)
        if code != OK:
            return code, value
        # The state is finite here, so the private plant context takes its positions.
        self._plant.SetPositions(self._context, self._robot, x[: self._nq])
        p_WT = self._tcp.CalcPoseInWorld(self._context).translation()
        return sample_violation(self._limits, t, w, p_WT, s)

    def _update(self, context, state) -> None:
        # ``state`` starts as a copy of the context's; the checks update it in place.
        s = state.get_mutable_value(self._state_index)
        if s[_TRIPPED] > 0 or not self._config.enabled:
            return
        t = context.get_time()
        code, value = self._check(
            t, self._state_port.Eval(context), self._wrench_port.Eval(context), s
        )
        if code != OK:
            s[_TRIPPED], s[_CODE], s[_T_TRIP], s[_VALUE] = 1.0, code, t, value

    def stop_reason(self, context) -> str | None:
        """The reason of a latched stop as one sentence, or None while all is well."""
        s = self._value(context)
        if s[_TRIPPED] <= 0:
            return None
        return describe(int(s[_CODE]), float(s[_VALUE]), float(s[_T_TRIP]), self._config)

    def run_finished(self, context) -> str | None:
        """For a simulator monitor: the reason once the arm has come to rest.

        That is the stop ramp plus SETTLE_S for the servo to follow it (the log then shows
        the whole stop). ``context`` is this system's own; ``ns_drake.sim.simulate`` takes
        the monitor itself as its ``stop_check`` and looks that context up once per run.
        """
        latched = context.get_discrete_state(self._state_index)
        if latched.GetAtIndex(_TRIPPED) <= 0:  # The usual case, at every step.
            return None
        end = latched.GetAtIndex(_T_TRIP) + self._config.stop_ramp_s + SETTLE_S
        if context.get_time() >= end:
            return self.stop_reason(context)
        return None


def describe(code: int, value: float, t: float, c: SafetyConfig) -> str:
    """One sentence per reason code, naming the limit's scenario key."""
    what = {
        FORCE: f"force {value:.1f} N over safety.max_force_n = {c.max_force_n:g} N",
        FORCE_AXIS: f"force {value:.1f} N on one axis over safety.max_force_axis_n = "
        f"{c.max_force_axis_n:g} N",
        TORQUE: f"torque {value:.2f} Nm over safety.max_torque_nm = {c.max_torque_nm:g} Nm",
        JOINT_LIMIT: f"joint {value:.0f} within safety.joint_margin_deg = "
        f"{c.joint_margin_deg:g} deg of its limit",
        JOINT_SPEED: f"joint {value:.0f} faster than safety.max_joint_speed_fraction = "
        f"{c.max_joint_speed_fraction:g} of its limit",
        WORKSPACE: f"TCP {value:.3f} m from the task origin, over safety.workspace_radius_m = "
        f"{c.workspace_radius_m:g} m",
        SENSOR_NAN: "F/T sensor reading is NaN",
        SENSOR_DROPOUT: f"F/T sensor dropout: {value:.0f} identical samples "
        f"(safety.stuck_samples = {c.stuck_samples})",
        CONTACT_LOST: f"contact lost for {value:.2f} s (safety.contact_loss_s = "
        f"{c.contact_loss_s:g} s)",
        STATE_NAN: "robot state is NaN",
    }.get(code, f"unknown reason {code}")
    return f"safe stop at t = {t:.3f} s: {what}"

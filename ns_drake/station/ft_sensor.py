"""A 6-axis force/torque sensor between the robot flange and the tool.

Drake gives the reaction of the weld joint that holds the tool: the spatial force of the
flange on the tool, at the tool's weld frame, expressed in that frame. A real F/T sensor,
after the usual tool-weight calibration, reports the load the *tool applies to the
environment*. This system turns the first into the second:

    F_tool_on_env = F_flange_on_tool + m_tool g             (forces, world frame)
    tau_tool_on_env = tau_flange_on_tool + p_SCm x m_tool g   (about the sensor origin)

which is exact at rest and in contact (the tool's own inertia loads appear only while it
accelerates, as on a real sensor). Bias and white Gaussian noise are added, then an
optional PT1 filter; the result is held between samples (discrete state), so readers see
a sampled sensor, never a direct feedthrough of the plant. Faults can be injected for
robustness tests: NaN readings, and dropout (the last sample repeated, as when a field
bus delivers no new data).

Wrench layout on every port: ``[fx, fy, fz, tx, ty, tz]`` (forces first, as F/T sensors
report them; note this is the reverse of Drake's ``SpatialForce`` [torque; force]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, Frame, JointIndex, ModelInstanceIndex
from pydrake.systems.framework import LeafSystem

from ns_drake._jit import jit

GRAVITY = np.array([0.0, 0.0, -9.81])
_ZERO6 = np.zeros(6)


@dataclass(frozen=True)
class Window:
    """A time window [start, start + duration); ``start < 0`` means never."""

    start_s: float = -1.0
    duration_s: float = 0.0

    def active(self, t: float) -> bool:
        return 0.0 <= self.start_s <= t < self.start_s + self.duration_s


_NEVER = Window()


@dataclass(frozen=True)
class SensorFaults:
    """Faults of the sensor signal for robustness tests."""

    nan: Window = _NEVER
    dropout: Window = _NEVER


@jit
def _tool_on_environment(tau_flange, f_flange, R_WS, weight_W, p_SCm, bias, std, noise):
    """[f; tau] of the tool on the environment in S (module docstring), biased, noisy."""
    g_S = R_WS.T @ weight_W
    w = np.empty(6)
    w[:3] = f_flange + g_S
    w[3] = tau_flange[0] + p_SCm[1] * g_S[2] - p_SCm[2] * g_S[1]
    w[4] = tau_flange[1] + p_SCm[2] * g_S[0] - p_SCm[0] * g_S[2]
    w[5] = tau_flange[2] + p_SCm[0] * g_S[1] - p_SCm[1] * g_S[0]
    return w + bias + std * noise


@jit
def _rotate_wrench(R_WS, w_S):
    out = np.empty(6)
    out[:3] = R_WS @ w_S[:3]
    out[3:] = R_WS @ w_S[3:]
    return out


class ForceTorqueSensor(LeafSystem):
    """Six-axis F/T sensor read from a weld joint's reaction force.

    .. pydrake_system::

        name: ForceTorqueSensor
        input_ports:
        - reaction_forces
        - robot_state
        - noise
        output_ports:
        - wrench_sensor
        - wrench_world

    ``reaction_forces`` is the plant's reaction-force output (a list of SpatialForce by
    joint index). ``robot_state`` is the robot model instance's [q; v], used only for the
    sensor's orientation. ``noise`` is a 6-vector of unit-variance white noise (e.g. a
    Drake ``RandomSource``), scaled here by the configured standard deviations, so a run is
    reproducible from the Context's random seed. ``wrench_sensor`` is expressed in the
    sensor frame, ``wrench_world`` in world; both are about the sensor frame origin.
    """

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        weld_index: JointIndex,
        tool_bodies: list[BodyIndex],
        rate_hz: float = 4000.0,
        noise_std_n: float = 0.0,
        noise_std_nm: float = 0.0,
        bias: np.ndarray | None = None,
        filter_time_constant_s: float = 0.0,
        gravity_compensation: bool = True,
        faults: SensorFaults | None = None,
    ) -> None:
        """
        Args:
            plant: the finalized plant holding robot, weld and tool.
            robot: the robot model instance (its positions fix the sensor pose).
            weld_index: the weld joint between flange (parent) and tool (child).
            tool_bodies: the bodies whose weight the sensor is calibrated for.
            rate_hz: sampling rate.
            noise_std_n, noise_std_nm: white noise per force / torque axis.
            bias: constant 6-vector offset [N, Nm] added to the sensor-frame reading.
            filter_time_constant_s: PT1 time constant, 0 for none.
            gravity_compensation: remove the tool weight (a calibrated sensor does).
            faults: injected faults (NaN readings, dropout = the last sample repeated).
        """
        super().__init__()
        self._plant = plant
        self._robot = robot
        self._context = plant.CreateDefaultContext()
        weld = plant.get_joint(weld_index)
        self._weld_index = int(weld_index)
        self._frame: Frame = weld.frame_on_child()
        self._period = 1.0 / rate_hz
        self._noise_std = np.r_[np.full(3, noise_std_n), np.full(3, noise_std_nm)]
        self._bias = np.zeros(6) if bias is None else np.asarray(bias, float).copy()
        self._alpha = (
            1.0
            if filter_time_constant_s <= 0.0
            else 1.0 - np.exp(-self._period / filter_time_constant_s)
        )
        # Tool weight and its centre of mass in the sensor frame S, from the model itself
        # (what a calibration routine would identify).
        mass, p_SCm = 0.0, np.zeros(3)
        if gravity_compensation:
            for b in tool_bodies:
                body = plant.get_body(b)
                X_SB = plant.CalcRelativeTransform(self._context, self._frame, body.body_frame())
                m_b = body.default_mass()
                p_SBcm = X_SB @ body.default_com()
                mass += m_b
                p_SCm += m_b * p_SBcm
            p_SCm = p_SCm / mass if mass > 0 else p_SCm
        self._tool_mass = mass
        self._p_SCm = p_SCm
        self._weight_W = mass * GRAVITY
        self._nq = plant.num_positions(robot)
        self._nan = faults.nan if faults is not None else _NEVER
        self._dropout = faults.dropout if faults is not None else _NEVER

        nx = plant.num_positions(robot) + plant.num_velocities(robot)
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()])
        )
        self._state_port = self.DeclareVectorInputPort("robot_state", nx)
        self._noise_port = self.DeclareVectorInputPort("noise", 6)
        self._sensor_state = self.DeclareDiscreteState(6)
        self._world_state = self.DeclareDiscreteState(6)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self._wrench_sensor_port = self.DeclareStateOutputPort("wrench_sensor", self._sensor_state)
        self._wrench_world_port = self.DeclareStateOutputPort("wrench_world", self._world_state)

    @property
    def tool_mass(self) -> float:
        """The calibrated tool mass [kg]."""
        return self._tool_mass

    def _sample(self, context) -> tuple[np.ndarray, np.ndarray]:
        """One reading: (wrench in the sensor frame with bias and noise, R_WS)."""
        q = self._state_port.Eval(context)[: self._nq]
        self._plant.SetPositions(self._context, self._robot, q)
        R_WS = self._frame.CalcRotationMatrixInWorld(self._context).matrix()
        F = self._reaction_port.Eval(context)[self._weld_index]
        noise = self._noise_port.Eval(context) if self._noise_port.HasValue(context) else _ZERO6
        w = _tool_on_environment(
            F.rotational(),
            F.translational(),
            R_WS,
            self._weight_W,
            self._p_SCm,
            self._bias,
            self._noise_std,
            noise,
        )
        return w, R_WS

    def _store(self, wrench_S: np.ndarray, R_WS: np.ndarray, state) -> None:
        state.get_mutable_vector(self._sensor_state).SetFromVector(wrench_S)
        state.get_mutable_vector(self._world_state).SetFromVector(_rotate_wrench(R_WS, wrench_S))

    def _initialize(self, context, state) -> None:
        # Start the filter at the first reading so a run does not begin with a transient.
        w, R_WS = self._sample(context)
        self._store(w, R_WS, state)

    def _update(self, context, state) -> None:
        t = context.get_time()
        if self._dropout.active(t):
            return  # A dropped-out sensor repeats its last sample (the bus delivers no news).
        w, R_WS = self._sample(context)
        if self._nan.active(t):
            self._store(np.full(6, np.nan), R_WS, state)
            return
        prev = context.get_discrete_state(self._sensor_state).get_value()
        if not np.all(np.isfinite(prev)):
            prev = w  # Recovering from a fault: restart the filter at the fresh reading.
        self._store(prev + self._alpha * (w - prev), R_WS, state)

    # Stored port handles, for builders that wire this system by hand.
    def get_reaction_forces_input_port(self):
        return self._reaction_port

    def get_robot_state_input_port(self):
        return self._state_port

    def get_noise_input_port(self):
        return self._noise_port

    def get_wrench_sensor_output_port(self):
        return self._wrench_sensor_port

    def get_wrench_world_output_port(self):
        return self._wrench_world_port


__all__ = ["ForceTorqueSensor", "GRAVITY", "SensorFaults", "Window"]

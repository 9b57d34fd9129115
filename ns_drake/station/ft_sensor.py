"""A 6-axis force/torque sensor between the robot flange and the tool.

Drake gives the reaction of the weld joint that holds the tool: the spatial force of the
flange on the tool, at the tool's weld frame, expressed in that frame. A real F/T sensor,
after the usual tool-weight calibration, reports the load the *tool applies to the
environment*. This system turns the first into the second:

    F_tool_on_env = F_flange_on_tool + m_tool g             (forces, world frame)
    tau_tool_on_env = tau_flange_on_tool + p_SCm x m_tool g   (about the sensor origin)

which is exact at rest and in contact (the tool's own inertia loads appear only while it
accelerates, as on a real sensor). Bias and white Gaussian noise are added.

Cost: the reading is split where the signals change. The weld reaction and the sensor's
orientation change only at the plant's steps (1 kHz), so ``ForceTorqueSensor`` keeps
that part in a cache entry that depends on its plant inputs alone (one Python evaluation
per plant step), and adds the noise, which changes at the sensor rate (4 kHz), in a
cheap output calculation. ``add_sampler`` then holds the reading between samples in a
C++ ``ZeroOrderHold`` (or a discrete ``LinearSystem`` for the optional PT1), so readers
see a sampled sensor, never a direct feedthrough of the plant, without a Python event
at 4 kHz. Faults can be injected for robustness tests: NaN readings, and dropout (the
last sample repeated, as when a field bus delivers no new data); they need the sampler
to remember and to skip, so a run with a sensor fault samples with ``FaultySampler``.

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
from pydrake.systems.framework import DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import LinearSystem, ZeroOrderHold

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
def _tool_on_environment(tau_flange, f_flange, R_WS, weight_W, p_SCm, bias):
    """[w_S; R_WS] (15): w_S = [f; tau] of the tool on the environment in S (module
    docstring), biased, and the sensor's orientation, row-major."""
    g_S = R_WS.T @ weight_W
    out = np.empty(15)
    out[:3] = f_flange + g_S + bias[:3]
    out[3] = tau_flange[0] + p_SCm[1] * g_S[2] - p_SCm[2] * g_S[1] + bias[3]
    out[4] = tau_flange[1] + p_SCm[2] * g_S[0] - p_SCm[0] * g_S[2] + bias[4]
    out[5] = tau_flange[2] + p_SCm[0] * g_S[1] - p_SCm[1] * g_S[0] + bias[5]
    out[6:] = R_WS.ravel()
    return out


@jit
def _rotate_wrench(R_WS, w_S):
    out = np.empty(6)
    out[:3] = R_WS @ w_S[:3]
    out[3:] = R_WS @ w_S[3:]
    return out


@jit
def _noisy_reading(clean, std, noise, out):
    """out = [w_S + std * noise; R_WS (w_S + std * noise)] from clean = [w_S; R_WS]."""
    w_S = clean[:6] + std * noise
    out[:6] = w_S
    out[6:] = _rotate_wrench(np.ascontiguousarray(clean[6:].reshape(3, 3)), w_S)


class ForceTorqueSensor(LeafSystem):
    """Six-axis F/T sensor read from a weld joint's reaction force.

    .. pydrake_system::

        name: ForceTorqueSensor
        input_ports:
        - reaction_forces
        - robot_state
        - noise
        output_ports:
        - reading

    ``reaction_forces`` is the plant's reaction-force output (a list of SpatialForce by
    joint index). ``robot_state`` is the robot model instance's [q; v], used only for the
    sensor's orientation. ``noise`` is a 6-vector of unit-variance white noise (e.g. a
    Drake ``RandomSource`` at the sensor rate), scaled here by the configured standard
    deviations, so a run is reproducible from the Context's random seed. ``reading`` is
    [wrench in the sensor frame; the same in world] (12), about the sensor frame origin:
    a direct feedthrough, to be sampled (``add_sampler``).
    """

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        robot: ModelInstanceIndex,
        weld_index: JointIndex,
        tool_bodies: list[BodyIndex],
        noise_std_n: float = 0.0,
        noise_std_nm: float = 0.0,
        bias: np.ndarray | None = None,
        gravity_compensation: bool = True,
    ) -> None:
        """
        Args:
            plant: the finalized plant holding robot, weld and tool.
            robot: the robot model instance (its positions fix the sensor pose).
            weld_index: the weld joint between flange (parent) and tool (child).
            tool_bodies: the bodies whose weight the sensor is calibrated for.
            noise_std_n, noise_std_nm: white noise per force / torque axis.
            bias: constant 6-vector offset [N, Nm] added to the sensor-frame reading.
            gravity_compensation: remove the tool weight (a calibrated sensor does).
        """
        super().__init__()
        self._plant = plant
        self._robot = robot
        self._context = plant.CreateDefaultContext()
        weld = plant.get_joint(weld_index)
        self._weld_index = int(weld_index)
        self._frame: Frame = weld.frame_on_child()
        self._noise_std = np.r_[np.full(3, noise_std_n), np.full(3, noise_std_nm)]
        self._bias = np.zeros(6) if bias is None else np.asarray(bias, float).copy()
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

        nx = plant.num_positions(robot) + plant.num_velocities(robot)
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()])
        )
        self._state_port = self.DeclareVectorInputPort("robot_state", nx)
        self._noise_port = self.DeclareVectorInputPort("noise", 6)
        # The noise-free part, [w_S (6); R_WS (9)]: recomputed only when the plant moves on.
        self._clean = self.DeclareCacheEntry(
            "tool-on-environment wrench in S without noise, and R_WS",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(15)), calc=self._calc_clean),
            {
                self.input_port_ticket(self._reaction_port.get_index()),
                self.input_port_ticket(self._state_port.get_index()),
            },
        )
        self._reading_port = self.DeclareVectorOutputPort(
            "reading",
            12,
            self._calc_reading,
            prerequisites_of_calc={
                self._clean.ticket(),
                self.input_port_ticket(self._noise_port.get_index()),
            },
        )

    @property
    def tool_mass(self) -> float:
        """The calibrated tool mass [kg]."""
        return self._tool_mass

    def _calc_clean(self, context, value) -> None:
        q = self._state_port.Eval(context)[: self._nq]
        self._plant.SetPositions(self._context, self._robot, q)
        R_WS = self._frame.CalcRotationMatrixInWorld(self._context).matrix()
        F = self._reaction_port.Eval(context)[self._weld_index]
        value.set_value(
            _tool_on_environment(
                F.rotational(), F.translational(), R_WS, self._weight_W, self._p_SCm, self._bias
            )
        )

    def _calc_reading(self, context, output) -> None:
        noise = self._noise_port.Eval(context) if self._noise_port.HasValue(context) else _ZERO6
        out = output.get_mutable_value()
        _noisy_reading(self._clean.Eval(context), self._noise_std, noise, out)

    # Stored port handles, for builders that wire this system by hand.
    def get_reaction_forces_input_port(self):
        return self._reaction_port

    def get_robot_state_input_port(self):
        return self._state_port

    def get_noise_input_port(self):
        return self._noise_port

    def get_reading_output_port(self):
        return self._reading_port


class FaultySampler(LeafSystem):
    """Samples a sensor reading, with injected faults and an optional PT1.

    .. pydrake_system::

        name: FaultySampler
        input_ports:
        - reading
        output_ports:
        - sampled

    At each sample: during a ``dropout`` window nothing changes (the last sample is
    repeated); during a ``nan`` window the sample is NaN; otherwise the reading passes
    through the PT1 (restarted at the reading after a NaN). ``sampled`` is the held
    sample (discrete state).
    """

    def __init__(self, *, size: int, period_s: float, alpha: float, faults: SensorFaults):
        super().__init__()
        self._alpha = alpha
        self._faults = faults
        self._reading = self.DeclareVectorInputPort("reading", size)
        self._state = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("sampled", self._state)

    def _update(self, context, state) -> None:
        t = context.get_time()
        if self._faults.dropout.active(t):
            return  # A dropped-out sensor repeats its last sample (the bus delivers no news).
        if self._faults.nan.active(t):
            state.get_mutable_vector(self._state).SetFromVector(np.full(self._state_size, np.nan))
            return
        w = self._reading.Eval(context)
        prev = context.get_discrete_state(self._state).get_value()
        if not np.all(np.isfinite(prev)):
            prev = w  # Recovering from a fault: restart the filter at the fresh reading.
        state.get_mutable_vector(self._state).SetFromVector(prev + self._alpha * (w - prev))

    @property
    def _state_size(self) -> int:
        return self._reading.size()


def add_sampler(
    builder: DiagramBuilder,
    reading,
    *,
    rate_hz: float,
    filter_time_constant_s: float = 0.0,
    faults: SensorFaults | None = None,
    name: str = "ft_sampler",
):
    """A sampler at ``rate_hz`` for a reading port: what readers see is held between
    samples, one sample old at each sample time (as a sensor on a field bus).

    Without faults it is C++: a ``ZeroOrderHold``, or for a PT1 of time constant tau a
    discrete ``LinearSystem`` x+ = (1 - a) x + a u, y = x, a = 1 - exp(-h / tau) (each
    component filtered, the world-frame one in world). With faults, ``FaultySampler``.
    Its state is the held sample; start it at the first reading (``Station``'s
    ``set_initial_state`` does), so a run does not begin with a transient.
    """
    h = 1.0 / rate_hz
    n = reading.size()
    alpha = 1.0 if filter_time_constant_s <= 0.0 else 1.0 - np.exp(-h / filter_time_constant_s)
    if faults is not None and (faults.nan.start_s >= 0.0 or faults.dropout.start_s >= 0.0):
        sampler = FaultySampler(size=n, period_s=h, alpha=alpha, faults=faults)
    elif alpha < 1.0:
        eye = np.eye(n)
        sampler = LinearSystem((1.0 - alpha) * eye, alpha * eye, eye, np.zeros((n, n)), h)
    else:
        sampler = ZeroOrderHold(h, n)
    sampler = builder.AddNamedSystem(name, sampler)
    builder.Connect(reading, sampler.get_input_port())
    return sampler


__all__ = [
    "FaultySampler",
    "ForceTorqueSensor",
    "GRAVITY",
    "SensorFaults",
    "Window",
    "add_sampler",
]

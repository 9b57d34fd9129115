"""Meshcat extras: ligaments coloured by tension, the TCP path, and live sliders.

* ``LigamentLines`` draws each ligament as a line between its insertion points, coloured
  from blue (slack) to red (at ``full_tension_n``), at the visualizer's rate.
* ``TcpTrace`` draws the desired path (once, dashed grey) and the actual TCP trace.
* ``SliderClock`` and ``WarpedTrajectorySource``: a "speed scale" slider warps the task's
  time (tau' = s), so the references slow down or speed up smoothly while the simulation
  runs; ``ForceScale`` multiplies the desired force (and its rate) by a "force scale"
  slider. Slider values are polled at 20 Hz into discrete state, so the diagram stays a
  sampled system with reproducible behaviour when nobody touches a slider.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat, Rgba
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem
from pydrake.trajectories import PiecewisePolynomial

SLIDER_PERIOD_S = 0.05
DRAW_PERIOD_S = 1.0 / 30.0


class LigamentLines(LeafSystem):
    """Ligaments as lines coloured by tension.

    .. pydrake_system::

        name: LigamentLines
        input_ports:
        - plant_state
        - ligament_state
    """

    def __init__(
        self, *, meshcat: Meshcat, plant: MultibodyPlant, ligaments, full_tension_n: float = 100.0
    ) -> None:
        super().__init__()
        self._meshcat = meshcat
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._lig = ligaments
        self._n = ligaments.num_ligaments
        self._names = [spec.name for spec in ligaments.ligaments]
        self._full = full_tension_n
        self._state_port = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._lig_port = self.DeclareVectorInputPort("ligament_state", 3 * self._n)
        self.DeclarePeriodicPublishEvent(DRAW_PERIOD_S, 0.0, self._draw)
        self.DeclareForcedPublishEvent(self._draw)

    def _draw(self, context) -> None:
        self._plant.SetPositionsAndVelocities(self._context, self._state_port.Eval(context))
        tension = self._lig_port.Eval(context)[2 * self._n :]
        femur, tibia = self._lig.world_insertions(self._plant, self._context)
        for i, name in enumerate(self._names):
            a = min(max(tension[i] / self._full, 0.0), 1.0)
            self._meshcat.SetLine(
                f"/ligaments/{name}",
                np.c_[femur[i], tibia[i]],
                4.0,
                Rgba(0.2 + 0.8 * a, 0.3 * (1 - a), 1.0 - a, 1.0),
            )


class TcpTrace(LeafSystem):
    """The desired TCP path (drawn once) and the actual TCP trace.

    .. pydrake_system::

        name: TcpTrace
        input_ports:
        - robot_state
    """

    def __init__(
        self,
        *,
        meshcat: Meshcat,
        plant: MultibodyPlant,
        robot,
        tcp_frame,
        desired_W: np.ndarray,
        max_points: int = 4000,
    ) -> None:
        super().__init__()
        self._meshcat = meshcat
        self._plant = plant
        self._robot = robot
        self._tcp = tcp_frame
        self._context = plant.CreateDefaultContext()
        n = plant.num_positions(robot) + plant.num_velocities(robot)
        self._port = self.DeclareVectorInputPort("robot_state", n)
        self._trace = np.zeros((3, max_points))
        meshcat.SetLine("/tcp/desired", np.asarray(desired_W).T, 2.0, Rgba(0.4, 0.4, 0.4, 1.0))
        # The trace is a drawing, not part of the dynamics; its count lives in state.
        self._count = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(0.1, 0.0, self._append)

    def _append(self, context, state) -> None:
        k = int(context.get_discrete_state(self._count).get_value()[0])
        q = self._port.Eval(context)[: self._plant.num_positions(self._robot)]
        self._plant.SetPositions(self._context, self._robot, q)
        p = self._tcp.CalcPoseInWorld(self._context).translation()
        i = k % self._trace.shape[1]
        self._trace[:, i] = p
        m = min(k + 1, self._trace.shape[1])
        if m >= 2:
            self._meshcat.SetLine("/tcp/actual", self._trace[:, :m], 3.0, Rgba(0.1, 0.6, 1, 1))
        state.get_mutable_vector(self._count).SetAtIndex(0, k + 1)


class SliderClock(LeafSystem):
    """Task time warped by a "speed scale" slider: [tau; s] with tau' = s.

    .. pydrake_system::

        name: SliderClock
        output_ports:
        - clock
    """

    def __init__(self, *, meshcat: Meshcat, period: float, name: str = "speed scale") -> None:
        super().__init__()
        self._meshcat = meshcat
        self._name = name
        self._h = period
        meshcat.AddSlider(name, 0.0, 2.0, 0.05, 1.0)
        self._clock = self.DeclareDiscreteState(np.array([0.0, 1.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)
        self.DeclareStateOutputPort("clock", self._clock)

    def _tick(self, context, state) -> None:
        tau, s = context.get_discrete_state(self._clock).get_value()
        t = context.get_time()
        # Poll the slider at ~20 Hz, not at every tick (a browser round trip is slow).
        if int(t / SLIDER_PERIOD_S) != int((t - self._h) / SLIDER_PERIOD_S):
            s = float(self._meshcat.GetSliderValue(self._name))
        state.get_mutable_vector(self._clock).SetFromVector([tau + self._h * s, s])


class WarpedTrajectorySource(LeafSystem):
    """[x(tau); s * xdot(tau)] of a trajectory on a warped clock [tau; s].

    .. pydrake_system::

        name: WarpedTrajectorySource
        input_ports:
        - clock
        output_ports:
        - output
    """

    def __init__(self, traj: PiecewisePolynomial) -> None:
        super().__init__()
        self._traj = traj
        self._rate = traj.derivative(1)
        m = traj.rows()
        self._clock = self.DeclareVectorInputPort("clock", 2)
        self.DeclareVectorOutputPort("output", 2 * m, self._calc)

    def _calc(self, context, out) -> None:
        tau, s = self._clock.Eval(context)
        out.SetFromVector(np.r_[self._traj.value(tau).ravel(), s * self._rate.value(tau).ravel()])


class ForceScale(LeafSystem):
    """[f; fdot] scaled by a "force scale" slider (polled at 20 Hz into state).

    .. pydrake_system::

        name: ForceScale
        input_ports:
        - u
        output_ports:
        - y
    """

    def __init__(self, *, meshcat: Meshcat, size: int, name: str = "force scale") -> None:
        super().__init__()
        self._meshcat = meshcat
        self._name = name
        meshcat.AddSlider(name, 0.0, 2.0, 0.05, 1.0)
        self._u = self.DeclareVectorInputPort("u", size)
        self._scale = self.DeclareDiscreteState(np.array([1.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(SLIDER_PERIOD_S, 0.0, self._poll)
        self.DeclareVectorOutputPort(
            "y",
            size,
            lambda c, out: out.SetFromVector(
                c.get_discrete_state(self._scale).get_value()[0] * self._u.Eval(c)
            ),
        )

    def _poll(self, context, state) -> None:
        state.get_mutable_vector(self._scale).SetAtIndex(
            0, float(self._meshcat.GetSliderValue(self._name))
        )


def desired_path_in_world(
    position: PiecewisePolynomial, X_WK: RigidTransform, rows, samples: int = 2000
) -> np.ndarray:
    """World points of a task-frame path (``rows`` says which K axes the values are)."""
    t = np.linspace(position.start_time(), position.end_time(), samples)
    p_K = np.zeros((samples, 3))
    values = np.array([position.value(ti).ravel() for ti in t])
    for j, axis in enumerate(rows):
        p_K[:, axis] = values[:, j]
    return np.array([X_WK.multiply(p) for p in p_K])

"""Wiring shared by the experiment diagrams: references into a controller, a controller
into the station, the standard logs.

Every controller of ns_drake has the same port contract (robot_state, wrench_measured,
x_desired, xdot_desired, f_desired, fdot_desired -> desired_state, diagnostics), so one set
of helpers serves the contact and the knee experiments and any user diagram.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Demultiplexer, MatrixGain, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.config.scenario import SafetyConfig
from ns_drake.sim import runner
from ns_drake.sim.runner import Logs
from ns_drake.station.safety import SafetyMonitor
from ns_drake.station.station import Station
from ns_drake.viz.meshcat import ForceScale, SliderClock, WarpedTrajectorySource

LOG_PERIOD_S = 0.002


def nominal_task_frame(scenario) -> RigidTransform:
    """K: the environment's *nominal* frame (the controller never sees surface_offset_m)."""
    return RigidTransform(np.asarray(scenario.environment.position_m, dtype=float))


def make_station_controller(
    scenario, station: Station, X_WK: RigidTransform, position_axes, force_directions
) -> LeafSystem:
    """The controller selected by ``controller.kind`` for the station's robot and tool,
    with the scenario's gains and safety saturation."""
    from ns_drake.control import factory  # (imports every law; only builders need it)

    return factory.make_controller(
        scenario.controller.kind,
        plant=station.plant,
        robot=station.rx90b,
        tcp_frame=station.tcp_frame,
        X_WK=X_WK,
        position_axes=position_axes,
        force_directions=force_directions,
        config=scenario.controller,
        max_force_n=scenario.safety.max_force_n,
        stop_ramp_s=scenario.safety.stop_ramp_s,
    )


def connect_controller(builder: DiagramBuilder, station: Station, controller: LeafSystem) -> None:
    """Measured state and wrench (world) into the controller, its command into the servo."""
    builder.Connect(station.GetOutputPort("rx90b.state"), controller.GetInputPort("robot_state"))
    builder.Connect(
        station.GetOutputPort("ft_sensor.wrench_world"), controller.GetInputPort("wrench_measured")
    )
    builder.Connect(
        controller.GetOutputPort("desired_state"), station.GetInputPort("rx90b.desired_state")
    )


def add_safety_monitor(
    builder: DiagramBuilder,
    station: Station,
    controller: LeafSystem,
    X_WK,
    force_directions,
    safety: SafetyConfig,
) -> SafetyMonitor:
    """A SafetyMonitor on the station's measurements, latching the controller's stop."""
    monitor = builder.AddNamedSystem(
        "safety_monitor",
        SafetyMonitor(
            plant=station.plant,
            robot=station.rx90b,
            tcp_frame=station.tcp_frame,
            X_WK=X_WK,
            force_directions=np.asarray(force_directions),
            config=safety,
        ),
    )
    builder.Connect(station.GetOutputPort("rx90b.state"), monitor.GetInputPort("robot_state"))
    builder.Connect(
        station.GetOutputPort("ft_sensor.wrench_world"), monitor.GetInputPort("wrench_world")
    )
    builder.Connect(monitor.get_stop_output_port(), controller.GetInputPort("stop"))
    return monitor


def add_pose_reference(
    builder: DiagramBuilder,
    traj: PiecewisePolynomial,
    selection: np.ndarray,
    controller: LeafSystem,
    name: str = "pose_reference",
    clock: OutputPort | None = None,
) -> LeafSystem:
    """A task trajectory s(t) (m values) mapped into the 6-D x_desired / xdot_desired.

    ``selection`` (6 x m) places the trajectory's values in [theta; p] of the task frame
    (and, the same, their rates in [w; v]); rows it leaves at zero hold the start pose.
    With a ``clock`` ([tau; s], e.g. a speed slider's) the trajectory runs on that time.
    """
    m = traj.rows()
    source = _trajectory_source(builder, traj, name, clock)  # [s; sdot]
    pick_x = np.hstack((selection, np.zeros((6, m))))
    pick_xdot = np.hstack((np.zeros((6, m)), selection))
    to_x = builder.AddNamedSystem(f"{name}.x_desired", MatrixGain(pick_x))
    to_xdot = builder.AddNamedSystem(f"{name}.xdot_desired", MatrixGain(pick_xdot))
    builder.Connect(source.get_output_port(), to_x.get_input_port())
    builder.Connect(source.get_output_port(), to_xdot.get_input_port())
    builder.Connect(to_x.get_output_port(), controller.GetInputPort("x_desired"))
    builder.Connect(to_xdot.get_output_port(), controller.GetInputPort("xdot_desired"))
    return source


def _trajectory_source(builder, traj, name: str, clock: OutputPort | None) -> LeafSystem:
    if clock is None:
        return builder.AddNamedSystem(name, TrajectorySource(traj, 1, True))
    source = builder.AddNamedSystem(name, WarpedTrajectorySource(traj))
    builder.Connect(clock, source.get_input_port())
    return source


def add_force_reference(
    builder: DiagramBuilder,
    traj: PiecewisePolynomial,
    controller: LeafSystem,
    name: str = "force_reference",
    clock: OutputPort | None = None,
    scale: LeafSystem | None = None,
) -> LeafSystem:
    """A force trajectory (one row per force axis) into f_desired and fdot_desired.

    ``clock`` warps its time (see add_pose_reference); ``scale`` (e.g. a ForceScale
    slider system) is inserted between the trajectory and the controller.
    """
    m = traj.rows()
    source = _trajectory_source(builder, traj, name, clock)  # [f; fdot]
    split = builder.AddNamedSystem(f"{name}.split", Demultiplexer([m, m]))
    if scale is None:
        builder.Connect(source.get_output_port(), split.get_input_port())
    else:
        builder.Connect(source.get_output_port(), scale.get_input_port())
        builder.Connect(scale.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), controller.GetInputPort("f_desired"))
    builder.Connect(split.get_output_port(1), controller.GetInputPort("fdot_desired"))
    return source


def add_sliders(builder: DiagramBuilder, meshcat, rate_hz: float, force_axes: int):
    """Meshcat sliders for the speed scale (a warped clock) and the force level."""
    clock = builder.AddNamedSystem(
        "speed_slider", SliderClock(meshcat=meshcat, period=1.0 / rate_hz)
    )
    scale = builder.AddNamedSystem("force_slider", ForceScale(meshcat=meshcat, size=2 * force_axes))
    return clock.get_output_port(), scale


def add_standard_logs(
    builder: DiagramBuilder,
    station: Station,
    controller: LeafSystem,
    pose: TrajectorySource,
    force: TrajectorySource,
    period: float = LOG_PERIOD_S,
) -> Logs:
    """state, wrench_world, diagnostics, pose_desired, force_desired (see README, log.npz)."""
    logs = Logs()
    logs.add(builder, "state", station.GetOutputPort("rx90b.state"), period)
    logs.add(builder, "wrench_world", station.GetOutputPort("ft_sensor.wrench_world"), period)
    logs.add(builder, "diagnostics", controller.GetOutputPort("diagnostics"), period)
    logs.add(builder, "pose_desired", pose.get_output_port(), period)
    logs.add(builder, "force_desired", force.get_output_port(), period)
    return logs


def simulate_experiment(handles, scenario, *, meshcat=None, record=None, progress=False):
    """Simulates an experiment's diagram handles (diagram, station, q0, monitor, logs, task)
    for the scenario's duration (0 = the task's); returns (outcome, log).

    The arm starts at rest at ``handles.q0``; the safety monitor's stop ends the run once
    the arm is at rest. Never raises for a fault inside the run (see runner.simulate).
    """
    duration = scenario.duration_s or handles.task.duration_s
    monitor = handles.monitor
    outcome = runner.simulate(
        handles.diagram,
        handles.diagram.CreateDefaultContext(),
        duration,
        seed=scenario.seed,
        progress=progress,
        meshcat=meshcat,
        record=record,
        setup=lambda context: handles.station.set_initial_state(context, handles.q0),
        stop_check=lambda context: monitor.run_finished(monitor.GetMyContextFromRoot(context)),
    )
    return outcome, handles.logs.arrays(handles.diagram, outcome.context)

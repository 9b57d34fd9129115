"""The contact experiment (paper, "Evaluation of the contact control", Table 1) as a diagram.

``build_contact_diagram(scenario)`` wires the station (femur replica on a tibia plateau,
or a probe on a flat surface), the null-space contact controller and the task references
(logo path and normal-force profile as PiecewisePolynomials) and logs what the paper
measures. The controller knows the plateau's nominal frame K (origin at the nominal
surface height, z along the normal) but not the surface itself: its height, shape,
offset and stiffness are the station's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import Diagram, DiagramBuilder

from ns_drake.config.scenario import Scenario
from ns_drake.control.base import TaskSpaceController
from ns_drake.experiments.metrics import contact_metrics
from ns_drake.experiments.tasks import TaskTrajectories, make_contact_task
from ns_drake.experiments.wiring import (
    add_force_reference,
    add_pose_reference,
    add_safety_monitor,
    add_sliders,
    add_standard_logs,
    connect_controller,
    make_station_controller,
    nominal_task_frame,
    simulate_experiment,
)
from ns_drake.sim.runner import Logs
from ns_drake.station.kinematics import solve_ik
from ns_drake.station.safety import SafetyMonitor
from ns_drake.station.station import Station, make_station
from ns_drake.viz.meshcat import TcpTrace, desired_path_in_world

# Contact task rows of [w; v] in K: attitude held (w_x, w_y, w_z) and the two in-plane
# translations (v_x, v_y). Five rows on a six-joint arm leave exactly the one-dimensional
# null space the normal force needs (the paper's "virtual redundancy").
CONTACT_POSITION_AXES = (0, 1, 2, 3, 4)
# The push direction: into the surface, -z of K (the force on the tool, n_f, is +z).
CONTACT_FORCE_DIRECTIONS = ((0.0, 0.0, -1.0),)
# The tool points down onto the surface: tool z = -world z.
TOOL_DOWN = RollPitchYaw(np.pi, 0.0, 0.0).ToRotationMatrix()


def task_frame(scenario: Scenario) -> RigidTransform:
    """K: the surface's nominal frame (the controller does not know surface_offset_m)."""
    return nominal_task_frame(scenario)


def make_task(scenario: Scenario) -> TaskTrajectories:
    t = scenario.task
    return make_contact_task(
        speed_mm_s=t.speed_mm_s,
        pause_s=t.pause_s,
        t_start=t.lead_in_s,
        f_min=t.force_min_n,
        f_max=t.force_max_n,
        f_contact=t.force_min_n,
    )


def make_controller(scenario: Scenario, station: Station, X_WK: RigidTransform):
    """The controller selected by ``controller.kind`` on this task's axes."""
    return make_station_controller(
        scenario, station, X_WK, CONTACT_POSITION_AXES, CONTACT_FORCE_DIRECTIONS
    )


def start_configuration(station: Station, scenario: Scenario, X_WK, p_K: np.ndarray):
    """Joint positions with the TCP at ``p_K`` (in K), tool pointing down."""
    X_WT = RigidTransform(X_WK.rotation().multiply(TOOL_DOWN), X_WK.multiply(p_K))
    return solve_ik(
        station.plant, station.rx90b, station.tcp_frame, X_WT, station.initial_positions()
    )


@dataclass
class ContactDiagram:
    diagram: Diagram
    station: Station
    controller: TaskSpaceController
    task: TaskTrajectories
    X_WK: RigidTransform
    q0: np.ndarray
    logs: Logs
    monitor: SafetyMonitor


def build_contact_diagram(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    task: TaskTrajectories | None = None,
    sliders: bool = False,
) -> ContactDiagram:
    """Station + contact controller + references + logs, ready to simulate.

    With a ``meshcat``, the desired and actual TCP paths are drawn; ``sliders`` adds the
    speed-scale and force-scale sliders (for a live view).
    """
    task = make_task(scenario) if task is None else task
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario, meshcat))
    X_WK = task_frame(scenario)
    controller = builder.AddNamedSystem("controller", make_controller(scenario, station, X_WK))

    # The path [x, y] goes to the in-plane position rows of x_desired = [theta; p] in K;
    # theta = 0 holds the start attitude.
    selection = np.zeros((6, 2))
    selection[3, 0] = selection[4, 1] = 1.0
    clock, scale = (None, None)
    if meshcat is not None and sliders:
        clock, scale = add_sliders(builder, meshcat, scenario.controller.rate_hz, 1)
    path = add_pose_reference(
        builder, task.position, selection, controller, "path_reference", clock=clock
    )
    force = add_force_reference(builder, task.force, controller, clock=clock, scale=scale)
    connect_controller(builder, station, controller)
    if meshcat is not None:
        trace = builder.AddNamedSystem(
            "tcp_trace",
            TcpTrace(
                meshcat=meshcat,
                plant=station.plant,
                robot=station.rx90b,
                tcp_frame=station.tcp_frame,
                desired_W=desired_path_in_world(task.position, X_WK, rows=(0, 1)),
            ),
        )
        builder.Connect(station.GetOutputPort("rx90b.state"), trace.get_input_port())
    monitor = add_safety_monitor(
        builder, station, controller, X_WK, CONTACT_FORCE_DIRECTIONS, scenario.safety
    )
    logs = add_standard_logs(builder, station, controller, path, force)
    diagram = builder.Build()
    diagram.set_name("contact_experiment")

    x0, y0 = task.position.value(0.0).ravel()
    q0 = start_configuration(
        station, scenario, X_WK, np.array([x0, y0, scenario.task.approach_gap_m])
    )
    return ContactDiagram(diagram, station, controller, task, X_WK, q0, logs, monitor)


def tcp_positions_in_task_frame(cd: ContactDiagram, q: np.ndarray) -> np.ndarray:
    """TCP positions in K for logged joint positions (N x 6) -> (N x 3)."""
    plant = cd.station.plant
    context = plant.CreateDefaultContext()
    X_KW = cd.X_WK.inverse()
    out = np.empty((len(q), 3))
    for i, qi in enumerate(q):
        plant.SetPositions(context, cd.station.rx90b, qi)
        out[i] = X_KW.multiply(cd.station.tcp_frame.CalcPoseInWorld(context).translation())
    return out


def evaluate(cd: ContactDiagram, log: dict[str, np.ndarray]) -> dict:
    """The paper's Table 1 measures over the logo path (from its start to its end).

    Position error: in-plane Euclidean norm of (desired - actual TCP). Force error:
    |f_d - f| with f the F/T sensor's compression reading (noisy, unfiltered: what a lab
    logs), f = -d . F_tool_on_env along the push direction.
    """
    t = log["state_t"]
    p_K = tcp_positions_in_task_frame(cd, log["state"][:, :6])
    f = -(cd.X_WK.rotation().inverse().matrix() @ log["wrench_world"][:, :3].T)[2]
    metrics = contact_metrics(
        t,
        log["pose_desired"][:, :2],
        p_K[:, :2],
        log["force_desired"][:, 0],
        f,
        t_start=cd.task.t_task_start_s,
        t_end=cd.task.t_task_end_s,
    )
    log["tcp_K"] = p_K
    log["force_measured"] = f
    return metrics


def run(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    record=None,
    progress: bool = False,
    sliders: bool = False,
) -> tuple[dict, dict[str, np.ndarray], ContactDiagram]:
    """Builds and simulates the experiment; returns (metrics, log, diagram handles).

    Never raises for a fault inside the run: the metrics' ``status`` says how it ended.
    """
    cd = build_contact_diagram(scenario, meshcat, sliders=sliders)
    outcome, log = simulate_experiment(
        cd, scenario, meshcat=meshcat, record=record, progress=progress
    )
    metrics = evaluate(cd, log)
    metrics.update(
        speed_mm_s=scenario.task.speed_mm_s,
        sim_time_s=outcome.sim_time_s,
        wall_time_s=outcome.wall_time_s,
        status=outcome.status,
    )
    return metrics, log, cd

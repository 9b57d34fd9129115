"""The knee experiment (paper, "Multi-force control", Tables 2-3) as a diagram.

The RX90B holds a femur replica tied to a fixed tibia by four rope ligaments. The
multi-force controller (eq. 20-25) follows the flexion angle (a rotation about the knee's
flexion axis; the other two rotations are held) and regulates the 3-D force the femur
applies to the tibia, with position priority (forces in the null space of J_x, eq. 18/33)
or force priority (position filtered by N_f, eq. 36-37).

The task frame K is the tibia's knee frame (x anterior, y medial, z proximal, origin on
the flexion axis at 0 deg, see ns_drake.knee_geometry); its nominal pose is known to the
controller, the ligaments and the contact are not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder

from ns_drake.config.scenario import Scenario
from ns_drake.control.base import TaskSpaceController
from ns_drake.experiments.metrics import knee_metrics
from ns_drake.experiments.tasks import TaskTrajectories, make_knee_task
from ns_drake.experiments.wiring import (
    LOG_PERIOD_S,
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
from ns_drake.geometry.knee import FLEXION_AXIS_IN_KNEE_FRAME
from ns_drake.sim.runner import Logs
from ns_drake.station.kinematics import solve_ik
from ns_drake.station.safety import SafetyMonitor
from ns_drake.station.station import Station, make_station
from ns_drake.viz.meshcat import LigamentLines

# The three rotations are the position task: flexion follows the trajectory, the other two
# (varus-valgus, internal-external rotation) are held. That leaves a three-dimensional
# null space for the three force axes on the six-joint arm.
KNEE_POSITION_AXES = (0, 1, 2)
# Push directions of the femur on the tibia, in K: anterior (x), medial (y), compression
# (-z: the femur pushes down on the tibial plateau).
KNEE_FORCE_DIRECTIONS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0))
FORCE_AXIS_NAMES = ("anterior", "medial", "compression")


def task_frame(scenario: Scenario) -> RigidTransform:
    """K: the tibia's nominal frame (the controller does not know surface_offset_m)."""
    return nominal_task_frame(scenario)


def make_task(scenario: Scenario) -> TaskTrajectories:
    t = scenario.task
    return make_knee_task(
        max_deg=t.flexion_max_deg,
        rate_deg_s=t.flexion_rate_deg_s,
        pause_s=t.pause_s,
        t_start=t.lead_in_s,
        f_min=t.force_min_n,
        f_max=t.force_max_n,
        f_start=t.force_min_n,
    )


def make_controller(scenario: Scenario, station: Station, X_WK: RigidTransform):
    """The controller selected by ``controller.kind`` on this task's axes."""
    return make_station_controller(
        scenario, station, X_WK, KNEE_POSITION_AXES, KNEE_FORCE_DIRECTIONS
    )


@dataclass
class KneeDiagram:
    diagram: Diagram
    station: Station
    controller: TaskSpaceController
    task: TaskTrajectories
    X_WK: RigidTransform
    q0: np.ndarray
    logs: Logs
    monitor: SafetyMonitor


def build_knee_diagram(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    task: TaskTrajectories | None = None,
    sliders: bool = False,
) -> KneeDiagram:
    """Station (knee + ligaments) + multi-force controller + references + logs.

    With a ``meshcat``, the ligaments are drawn coloured by tension; ``sliders`` adds the
    speed-scale and force-scale sliders (for a live view).
    """
    task = make_task(scenario) if task is None else task
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario, meshcat))
    X_WK = task_frame(scenario)
    controller = builder.AddNamedSystem("controller", make_controller(scenario, station, X_WK))
    # The flexion angle theta becomes the rotation vector theta * axis of x_desired.
    selection = np.zeros((6, 1))
    selection[:3, 0] = FLEXION_AXIS_IN_KNEE_FRAME
    clock, scale = (None, None)
    if meshcat is not None and sliders:
        clock, scale = add_sliders(builder, meshcat, scenario.controller.rate_hz, 3)
    pose = add_pose_reference(
        builder, task.position, selection, controller, "flexion_reference", clock=clock
    )
    force = add_force_reference(builder, task.force, controller, clock=clock, scale=scale)
    connect_controller(builder, station, controller)
    if meshcat is not None:
        lines = builder.AddNamedSystem(
            "ligament_lines",
            LigamentLines(meshcat=meshcat, plant=station.plant, ligaments=station.ligaments),
        )
        builder.Connect(station.GetOutputPort("plant.state"), lines.GetInputPort("plant_state"))
        builder.Connect(
            station.GetOutputPort("ligaments.state"), lines.GetInputPort("ligament_state")
        )
    monitor = add_safety_monitor(
        builder, station, controller, X_WK, KNEE_FORCE_DIRECTIONS, scenario.safety
    )
    logs = add_standard_logs(builder, station, controller, pose, force)
    logs.add(builder, "ligaments", station.GetOutputPort("ligaments.state"), LOG_PERIOD_S)
    diagram = builder.Build()
    diagram.set_name("knee_experiment")
    # Start at 0 deg flexion with the femur lifted by approach_gap_m: the controller finds
    # the contact itself.
    X_WT = X_WK.multiply(RigidTransform([0.0, 0.0, scenario.task.approach_gap_m]))
    q0 = solve_ik(
        station.plant, station.rx90b, station.tcp_frame, X_WT, station.initial_positions()
    )
    return KneeDiagram(diagram, station, controller, task, X_WK, q0, logs, monitor)


def femur_motion_in_task_frame(kd: KneeDiagram, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flexion angle [rad] and knee-centre translation [m] in K for logged positions."""
    plant = kd.station.plant
    context = plant.CreateDefaultContext()
    R_KW = kd.X_WK.rotation().inverse().matrix()
    axis = np.asarray(FLEXION_AXIS_IN_KNEE_FRAME, dtype=float)
    angles, translations = np.empty(len(q)), np.empty((len(q), 3))
    for i, qi in enumerate(q):
        plant.SetPositions(context, kd.station.rx90b, qi)
        X_WT = kd.station.tcp_frame.CalcPoseInWorld(context)
        R_KT = R_KW @ X_WT.rotation().matrix()
        # For R = Rot(axis, theta): vee(R - R^T)/2 = sin(theta) axis and
        # (trace R - 1)/2 = cos(theta); exact for a pure flexion, and the flexion
        # component of a small off-axis rotation otherwise.
        w = 0.5 * np.array(
            [R_KT[2, 1] - R_KT[1, 2], R_KT[0, 2] - R_KT[2, 0], R_KT[1, 0] - R_KT[0, 1]]
        )
        angles[i] = np.arctan2(w @ axis, 0.5 * (np.trace(R_KT) - 1.0))
        translations[i] = kd.X_WK.inverse().multiply(X_WT.translation())
    return angles, translations


def evaluate(kd: KneeDiagram, log: dict[str, np.ndarray]) -> dict:
    """The paper's Table 2/3 measures over the flexion (from its start to its end)."""
    t = log["state_t"]
    angle, translation = femur_motion_in_task_frame(kd, log["state"][:, :6])
    D = np.asarray(KNEE_FORCE_DIRECTIONS)
    R_KW = kd.X_WK.rotation().inverse().matrix()
    f = (D @ R_KW @ log["wrench_world"][:, :3].T).T
    f_d = log["force_desired"][:, :3]
    metrics = knee_metrics(
        t,
        log["pose_desired"][:, 0],
        angle,
        f_d,
        f,
        t_start=kd.task.t_task_start_s,
        t_end=kd.task.t_task_end_s,
    )
    log["flexion_rad"] = angle
    log["knee_translation_K"] = translation
    log["force_measured"] = f
    return metrics


def run(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    record=None,
    progress: bool = False,
    sliders: bool = False,
) -> tuple[dict, dict[str, np.ndarray], KneeDiagram]:
    """Builds and simulates the experiment; returns (metrics, log, diagram handles).

    Never raises for a fault inside the run: the metrics' ``status`` says how it ended.
    """
    kd = build_knee_diagram(scenario, meshcat, sliders=sliders)
    outcome, log = simulate_experiment(
        kd, scenario, meshcat=meshcat, record=record, progress=progress
    )
    metrics = evaluate(kd, log)
    metrics.update(
        priority=scenario.controller.priority,
        sim_time_s=outcome.sim_time_s,
        wall_time_s=outcome.wall_time_s,
        status=outcome.status,
    )
    return metrics, log, kd

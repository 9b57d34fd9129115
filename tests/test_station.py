"""The station: joint servo bandwidth and tracking, F/T sensor accuracy, exported ports."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.config import load_scenario
from ns_drake.sim import Logs
from ns_drake.station.station import make_station

Q0 = np.radians([0.0, 30.0, 100.0, 0.0, 50.0, 0.0])


def _run(traj: PiecewisePolynomial, duration: float, overrides=(), force=None):
    """Drives the station's servo with a [q; qdot] trajectory; returns logs and station."""
    scenario = load_scenario(
        "station_demo", overrides=["sensor.noise_std_n=0", "sensor.noise_std_nm=0", *overrides]
    )
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    source = builder.AddSystem(TrajectorySource(traj, 1, True))
    builder.Connect(source.get_output_port(), station.GetInputPort("rx90b.desired_state"))
    if force is not None:
        value = builder.AddSystem(ConstantValueSource(AbstractValue.Make([force(station)])))
        builder.Connect(value.get_output_port(), station.GetInputPort("applied_spatial_force"))
    logs = Logs()
    logs.add(builder, "state", station.GetOutputPort("rx90b.state"), 5e-4)
    logs.add(builder, "desired", source.get_output_port(), 5e-4)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_state(context, traj.value(0.0).ravel())
    simulator.AdvanceTo(duration)
    return logs.arrays(context), station, simulator


def test_servo_step_response_has_finite_bandwidth_and_no_overspeed():
    # 0.01 rad keeps every joint in the servo's linear range (a 0.05 rad step saturates
    # J1-J3's effort limits and the saturated J2 then overshoots by ~60% through its
    # coupling with J3: real controllers never step, they interpolate).
    step = np.full(6, 0.01)
    # Zero-order hold: the command jumps by `step` at t = 0.1 s and holds for 1 s.
    traj = PiecewisePolynomial.ZeroOrderHold([0.0, 0.1, 1.1], np.c_[Q0, Q0 + step, Q0 + step])
    log, station, _ = _run(traj, 1.1)
    t, q, v = log["state_t"], log["state"][:, :6], log["state"][:, 6:]
    after = t >= 0.1
    frac = (q[after] - Q0) / step
    t10 = np.array([t[after][np.argmax(frac[:, j] >= 0.1)] for j in range(6)])
    t90 = np.array([t[after][np.argmax(frac[:, j] >= 0.9)] for j in range(6)])
    rise = t90 - t10
    # Critically damped 20 Hz servo: 10-90% rise = 3.36 / (2 pi 20) = 26.7 ms; the wrist's
    # inertia changes with the pose the gains were tuned at, so allow +-40%.
    assert np.all(rise > 0.016), rise
    assert np.all(rise < 0.038), rise
    overshoot = frac.max(axis=0) - 1.0
    assert np.all(overshoot < 0.05), overshoot
    assert np.abs(q[-1] - (Q0 + step)).max() < 1e-4
    limits = station.plant.GetVelocityUpperLimits()
    assert np.all(np.abs(v).max(axis=0) < limits)


def test_servo_tracks_a_sinusoid_with_velocity_feedforward():
    t = np.linspace(0.0, 2.0, 401)
    amp, w = 0.2, 2 * np.pi * 0.5
    q = Q0[:, None] + amp * np.sin(w * t)[None, :]
    qd = amp * w * np.cos(w * t)[None, :].repeat(6, axis=0)
    traj = PiecewisePolynomial.CubicHermite(t, q, qd)
    log, station, _ = _run(traj, 2.0)
    err = log["state"][:, :6] - log["desired"][:, :6]
    # Second-order servo with velocity feed-forward: error ~ (w / w_n)^2 A ~ 1e-4 rad; the
    # one-step lag of the sampled plant ports adds ~ A w h.
    assert np.abs(err[log["state_t"] > 0.2]).max() < 2e-3
    limits = station.plant.GetVelocityUpperLimits()
    assert np.all(np.abs(log["state"][:, 6:]).max(axis=0) < limits)


@pytest.mark.parametrize(
    "q_deg", [[0.0, 30.0, 100.0, 0.0, 50.0, 0.0], [35.0, -10.0, 80.0, 60.0, -40.0, 30.0]]
)
def test_ft_sensor_reads_a_known_load_after_gravity_compensation(q_deg):
    q = np.radians(q_deg)
    f_W = np.array([3.0, -7.0, 12.0])
    p_BoBq_B = np.array([0.01, -0.02, 0.13])  # Load applied at the probe's tip.

    def force(station):
        body = station.plant.GetBodyByName("probe", station.tool)
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = body.index()
        applied.p_BoBq_B = p_BoBq_B
        applied.F_Bq_W = SpatialForce(np.zeros(3), f_W)
        return applied

    traj = PiecewisePolynomial(q.reshape(6, 1))  # Constant: the source outputs [q; 0].
    log, station, simulator = _run(traj, 1.5, force=force)
    context = station.GetMyContextFromRoot(simulator.get_context())
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    assert np.abs(log["state"][-1, 6:]).max() < 1e-4  # At rest.
    w_S = station.GetOutputPort("ft_sensor.wrench").Eval(context)
    w_W = station.GetOutputPort("ft_sensor.wrench_world").Eval(context)
    X_WS = station.sensor_frame.CalcPoseInWorld(plant_context)
    X_WB = plant.GetBodyByName("probe", station.tool).EvalPoseInWorld(plant_context)
    # The tool applies -f to whoever pushes it with f; torque about the sensor origin.
    p_SQ_W = X_WB.multiply(p_BoBq_B) - X_WS.translation()
    expected_W = np.r_[-f_W, -np.cross(p_SQ_W, f_W)]
    np.testing.assert_allclose(w_W[:3], expected_W[:3], atol=0.05)
    np.testing.assert_allclose(w_W[3:], expected_W[3:], atol=0.005)
    R_SW = X_WS.rotation().inverse().matrix()
    np.testing.assert_allclose(w_S[:3], R_SW @ expected_W[:3], atol=0.05)
    np.testing.assert_allclose(w_S[3:], R_SW @ expected_W[3:], atol=0.005)


def test_station_exports_the_named_ports():
    station = make_station(load_scenario("station_demo"))
    assert station.get_name() == "station"
    for name in ["rx90b.desired_state", "applied_spatial_force"]:
        assert station.HasInputPort(name)
    for name in [
        "rx90b.state",
        "ft_sensor.wrench",
        "ft_sensor.wrench_world",
        "contact_results",
        "body_poses",
        "reaction_forces",
        "query_object",
        "rx90b.net_actuation",
    ]:
        assert station.HasOutputPort(name)
    assert station.GetInputPort("rx90b.desired_state").size() == 12
    assert station.GetOutputPort("ft_sensor.wrench").size() == 6


def test_physics_only_station_has_the_physics_and_no_python_system():
    """The benchmark's floor: the same plant and servo, none of our LeafSystems."""
    full = make_station(load_scenario("knee_flexion"))
    physics = make_station(load_scenario("knee_flexion"), physics_only=True)
    ours = [s.get_name() for s in physics.GetSystems() if type(s).__module__.startswith("ns_")]
    assert ours == []
    assert {"ligaments", "ft_sensor"} <= {s.get_name() for s in full.GetSystems()}
    for port in ("rx90b.desired_state", "applied_spatial_force"):
        assert physics.HasInputPort(port)
    assert physics.HasOutputPort("rx90b.state") and not physics.HasOutputPort("ft_sensor.wrench")
    assert physics.plant.num_positions() == full.plant.num_positions()

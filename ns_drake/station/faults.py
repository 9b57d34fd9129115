"""Faults injected into the station through the scenario's ``faults`` section.

* ``surface_drop``: the environment rides a stiff servoed slide along its normal, and a
  schedule drops it by ``surface_drop_depth_m``, holds and brings it back;
* ``soft_patch_*``: beyond ``soft_patch_x_m`` the flat surface is a separate body with a
  point stiffness of ``soft_patch_stiffness_n_m``.

(The F/T sensor's NaN and dropout faults live in ``ft_sensor``.)
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains, PrismaticJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.config import FaultsConfig, Scenario

# The soft patch of the flat surface (fault injection), a box whose top is at z = 0.
_SOFT_PATCH_SDF = """<?xml version="1.0"?>
<sdf version="1.9"><model name="soft_patch"><link name="soft_patch">
  <inertial><mass>0.1</mass></inertial>
  <visual name="top"><pose>{cx} 0 -0.005 0 0 0</pose>
    <geometry><box><size>{sx} 0.6 0.01</size></box></geometry>
    <material><diffuse>0.9 0.5 0.5 1</diffuse></material></visual>
  <collision name="top"><pose>{cx} 0 -0.005 0 0 0</pose>
    <geometry><box><size>{sx} 0.6 0.01</size></box></geometry>
    <drake:proximity_properties>
      <drake:rigid_hydroelastic/>
      <drake:point_contact_stiffness>{k}</drake:point_contact_stiffness>
      <drake:relaxation_time>0.0</drake:relaxation_time>
      <drake:mu_dynamic>{mu}</drake:mu_dynamic><drake:mu_static>{mu}</drake:mu_static>
    </drake:proximity_properties></collision>
</link></model></sdf>
"""


def add_surface_lift(plant: MultibodyPlant, env_body, X_WE: RigidTransform) -> PrismaticJoint:
    """Fault injection: the surface rides a stiff servoed slide along its normal."""
    mount = plant.AddFrame(FixedOffsetFrame("surface_mount", plant.world_frame(), X_WE))
    joint = plant.AddJoint(
        PrismaticJoint("surface_lift", mount, env_body.body_frame(), [0.0, 0.0, 1.0])
    )
    actuator = plant.AddJointActuator("surface_lift", joint, effort_limit=1e6)
    # ~1 kHz bandwidth on the surface's mass: a drop follows its schedule closely.
    m = max(env_body.default_mass(), 0.1)
    w = 2 * np.pi * 150.0
    actuator.set_controller_gains(PdControllerGains(p=m * w * w, d=2 * m * w))
    return joint


def connect_surface_drop(
    builder: DiagramBuilder, plant: MultibodyPlant, joint: PrismaticJoint, f: FaultsConfig
) -> None:
    """Drops the surface by surface_drop_depth_m (in 20 ms), holds, brings it back."""
    t0, hold, depth = f.surface_drop.start_s, f.surface_drop.duration_s, f.surface_drop_depth_m
    drop, rise = 0.02, 0.2
    times = [
        0.0,
        t0,
        t0 + drop,
        t0 + drop + hold,
        t0 + drop + hold + rise,
        t0 + drop + hold + rise + 1.0,
    ]
    z = np.array([[0.0, 0.0, -depth, -depth, 0.0, 0.0]])
    traj = PiecewisePolynomial.CubicShapePreserving(times, z, zero_end_point_derivatives=True)
    source = builder.AddNamedSystem("surface_drop_schedule", TrajectorySource(traj, 1, True))
    instance = joint.model_instance()
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    zero = builder.AddNamedSystem("surface_lift_feedforward", ConstantVectorSource([0.0]))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(instance))


def add_soft_patch(parser: Parser, plant: MultibodyPlant, surface_body, scenario: Scenario) -> None:
    """Fault injection: beyond x = soft_patch_x_m (in the surface frame) the flat
    surface is a separate body of point stiffness soft_patch_stiffness_n_m."""
    f, env = scenario.faults, scenario.environment
    half = 0.3  # The flat surface is 0.6 m square (models/environment/flat_surface.sdf).
    x0 = f.soft_patch_x_m
    length = half - x0
    sdf = _SOFT_PATCH_SDF.format(
        cx=x0 + 0.5 * length, sx=length, k=f.soft_patch_stiffness_n_m, mu=env.friction
    )
    patch = parser.AddModelsFromString(sdf, "sdf")[0]
    body = plant.get_body(plant.GetBodyIndices(patch)[0])
    # Raised 0.1 mm so the probe meets the soft patch, not the rigid top beneath it.
    plant.WeldFrames(surface_body.body_frame(), body.body_frame(), RigidTransform([0.0, 0.0, 1e-4]))

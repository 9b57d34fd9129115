"""The task a controller is given: robot, tool point, task frame, position rows, forces."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from ns_drake.control import projections as proj


def robot_velocity_indices(plant: MultibodyPlant, robot: ModelInstanceIndex) -> np.ndarray:
    """The robot's entries of the plant's velocity vector (its Jacobian columns), int64.

    Read through the plant's own mapping (``GetVelocitiesFromArray`` applied to the
    indices 0..num_velocities-1), so it holds whatever else the plant contains.
    """
    every = np.arange(plant.num_velocities(), dtype=float)
    return plant.GetVelocitiesFromArray(robot, every).astype(np.int64)


@dataclass(frozen=True)
class TaskSetup:
    """What every controller is built on, whatever its law.

    Attributes:
        plant: a finalized plant containing the robot (each controller makes a private
            context of it, overwritten from its ``robot_state`` input at every update).
        robot: the robot model instance.
        tcp_frame: the tool centre point frame (the contact point of eq. 16).
        X_WK: the task frame K in world; spatial velocities are [w; v] in K.
        position_axes: rows of [w; v] in K under position control (S_x of eq. 17).
        force_directions: push directions d_i in K, one per force axis (normalized by
            ``push_directions``); moving the tool along d_i increases f_i.
    """

    plant: MultibodyPlant
    robot: ModelInstanceIndex
    tcp_frame: Frame
    X_WK: RigidTransform
    position_axes: Sequence[int]
    force_directions: Sequence[Sequence[float]]

    def __post_init__(self) -> None:
        # Stored as tuples (the setup is immutable) and checked once, here.
        axes = tuple(int(a) for a in self.position_axes)
        proj.selection_matrix(axes, 6)  # No repeats, each row in [0, 6).
        D = np.atleast_2d(np.asarray(self.force_directions, dtype=float))
        if D.ndim != 2 or D.shape[1] != 3 or not np.all(np.linalg.norm(D, axis=1) > 0):
            raise ValueError(f"force directions must be non-zero 3-vectors, got {D.tolist()}")
        object.__setattr__(self, "position_axes", axes)
        object.__setattr__(self, "force_directions", tuple(map(tuple, D.tolist())))

    @property
    def num_force_axes(self) -> int:
        return len(self.force_directions)

    def push_directions(self) -> np.ndarray:
        """The unit push directions d_i in K as the rows of an (m, 3) array."""
        D = np.asarray(self.force_directions, dtype=float)
        return np.ascontiguousarray(D / np.linalg.norm(D, axis=1, keepdims=True))

    def velocity_indices(self) -> np.ndarray:
        """The robot's columns of the plant's Jacobians (``robot_velocity_indices``)."""
        return robot_velocity_indices(self.plant, self.robot)

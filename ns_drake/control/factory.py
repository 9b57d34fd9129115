"""One place that turns ``controller.kind`` into a controller LeafSystem.

Every kind has the same port contract (``TaskSpaceController``), so an experiment builds
its diagram once and the scenario picks the law::

    controller = make_controller(
        scenario.controller.kind,
        plant=station.plant,
        robot=station.rx90b,
        tcp_frame=station.tcp_frame,
        X_WK=X_WK,
        position_axes=CONTACT_POSITION_AXES,
        force_directions=CONTACT_FORCE_DIRECTIONS,
        config=scenario.controller,
        max_force_n=scenario.safety.max_force_n,
        stop_ramp_s=scenario.safety.stop_ramp_s,
    )

Which ``ControllerConfig`` keys each kind reads:

* all kinds: ``rate_hz`` and the shared gains of ``ControlGains`` (c, d, T, filters,
  task gains, guards);
* ``null_space``: also ``priority`` (position | force) and ``force_coupling``;
* ``tactile_motion``: also ``force_coupling`` (its law is the null-space law with a zero
  force target, always with position priority);
* ``fisher_mujtaba``: also ``force_coupling`` (its force axes per k_i or solved
  together; no priority: it uses no null space);
* ``raibert_craig``: nothing else (J^-1 maps every row exactly);
* ``admittance``: virtual mass, damping and stiffness per force axis derived from
  (c, d, T) by ``ns_drake.control.baselines.admittance_defaults`` (K = 0,
  D = c T / (2 d), M = D^2 / (4 c)), or given explicitly through ``admittance=``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from ns_drake.control.base import ControlGains, TaskSpaceController
from ns_drake.control.baselines import (
    AdmittanceController,
    AdmittanceParameters,
    FisherMujtabaController,
    RaibertCraigController,
    TactileMotionController,
)
from ns_drake.control.null_space import NullSpaceController

# The kinds ControllerConfig.kind allows, in the order tables list them.
KINDS = ("null_space", "raibert_craig", "fisher_mujtaba", "tactile_motion", "admittance")


def make_controller(
    kind: str,
    *,
    plant: MultibodyPlant,
    robot: ModelInstanceIndex,
    tcp_frame: Frame,
    X_WK: RigidTransform,
    position_axes: Sequence[int],
    force_directions: Sequence[Sequence[float]],
    config,
    max_force_n: float = np.inf,
    stop_ramp_s: float = 0.05,
    admittance: AdmittanceParameters | None = None,
) -> TaskSpaceController:
    """The controller of ``kind`` on the given task axes, gains from ``config``.

    Args:
        kind: one of ``KINDS`` (``ControllerConfig.kind``).
        plant: a finalized plant containing the robot.
        robot: the robot model instance.
        tcp_frame: the tool centre point frame.
        X_WK: the task frame K in world.
        position_axes: rows of [w; v] in K under position control.
        force_directions: unit push directions d_i in K, one per force axis.
        config: a ``ns_drake.scenario.ControllerConfig`` (or anything with its fields).
        max_force_n: f_desired is saturated to this (``scenario.safety.max_force_n``).
        stop_ramp_s: the safe stop's velocity ramp (``scenario.safety.stop_ramp_s``).
        admittance: only for ``admittance``: explicit virtual mass/damping/stiffness;
            None derives them from (c, d, T).
    """
    if kind not in KINDS:
        raise ValueError(f"controller kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if admittance is not None and kind != "admittance":
        raise ValueError(f"admittance parameters given for controller kind {kind!r}")
    common = dict(
        plant=plant,
        robot=robot,
        tcp_frame=tcp_frame,
        X_WK=X_WK,
        position_axes=position_axes,
        force_directions=force_directions,
        gains=ControlGains.from_config(config),
        rate_hz=config.rate_hz,
        max_force_n=max_force_n,
        stop_ramp_s=stop_ramp_s,
    )
    if kind == "null_space":
        return NullSpaceController(
            **common, priority=config.priority, coupling=config.force_coupling
        )
    if kind == "raibert_craig":
        return RaibertCraigController(**common)
    if kind == "fisher_mujtaba":
        return FisherMujtabaController(**common, coupling=config.force_coupling)
    if kind == "tactile_motion":
        return TactileMotionController(**common, coupling=config.force_coupling)
    return AdmittanceController(**common, admittance=admittance)


__all__ = ["KINDS", "make_controller"]

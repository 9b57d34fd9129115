"""Transitional (issue 13): the old import path and keyword constructor of the
null-space controller. New code: ``from ns_drake.control import NullSpaceController,
TaskSetup`` and ``NullSpaceController(setup, gains, priority=..., coupling=...)``. This
module goes once no caller uses it."""

from __future__ import annotations

from dataclasses import fields

from ns_drake.control.gains import ControlGains
from ns_drake.control.laws import null_space as _law
from ns_drake.control.task import TaskSetup

NullSpaceGains = ControlGains


class NullSpaceController(_law.NullSpaceController):
    """``NullSpaceController(plant=..., robot=..., tcp_frame=..., X_WK=...,
    position_axes=..., force_directions=..., gains=..., **options)``, as before issue 13.
    """

    def __init__(self, *, gains: ControlGains, **kwargs) -> None:
        setup = TaskSetup(**{f.name: kwargs.pop(f.name) for f in fields(TaskSetup)})
        super().__init__(setup, gains, **kwargs)


__all__ = ["NullSpaceController", "NullSpaceGains"]

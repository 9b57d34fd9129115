"""Transitional (issue 13): the old import path of ``ControlGains`` and
``TaskSpaceController``. Import them from ``ns_drake.control``; this module goes once
no caller uses it."""

from ns_drake.control.gains import ControlGains
from ns_drake.control.system import TaskSpaceController

__all__ = ["ControlGains", "TaskSpaceController"]

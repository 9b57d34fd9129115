"""Transitional (issue 13): the old import path of the baselines and the analysis.

The laws live in ``ns_drake.control.laws``, the analysis in ``ns_drake.control.analysis``;
import them from ``ns_drake.control``. This module goes once no caller uses it.
"""

from ns_drake.control.analysis import closed_loop_coupling, split_coupling, task_jacobians
from ns_drake.control.laws.admittance import (
    AdmittanceController,
    AdmittanceParameters,
    admittance_defaults,
)
from ns_drake.control.laws.fisher_mujtaba import FisherMujtabaController
from ns_drake.control.laws.raibert_craig import RaibertCraigController
from ns_drake.control.laws.tactile_motion import TactileMotionController

__all__ = [
    "RaibertCraigController",
    "FisherMujtabaController",
    "TactileMotionController",
    "AdmittanceController",
    "AdmittanceParameters",
    "admittance_defaults",
    "task_jacobians",
    "closed_loop_coupling",
    "split_coupling",
]

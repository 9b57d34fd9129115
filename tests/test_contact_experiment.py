"""The contact experiment without retuning on other materials and surface heights (issue 3).

The controller knows neither the plateau's stiffness nor its height: the same gains must
stay stable and keep contact with a hydroelastic modulus ten times softer and stiffer, and
with the surface a few millimetres higher or lower than nominal. Short runs: the 2 s
lead-in (approach and first contact) and the first seconds of the logo.
"""

from __future__ import annotations

import numpy as np
import pytest

from ns_drake.config.scenario import load_scenario
from ns_drake.experiments import contact as contact_experiment

DURATION = 3.5


@pytest.mark.parametrize(
    "overrides",
    [
        # Ten times softer: the condyles sink ~11 mm at 10 N and near 50 N the ellipsoids
        # would be engulfed (the hydroelastic force saturates at ~E x cross-section), so
        # the force range is capped at 20 N for this material.
        ["environment.contact_modulus_pa=2.0e4", "task.force_max_n=20"],
        ["environment.contact_modulus_pa=2.0e6"],
        ["environment.surface_offset_m=0.004"],
        ["environment.surface_offset_m=-0.004"],
    ],
)
def test_stable_without_retuning(overrides):
    scenario = load_scenario("contact_logo", overrides=[f"duration_s={DURATION}", *overrides])
    metrics, log, _ = contact_experiment.run(scenario)
    assert metrics["status"] == "ok"
    t, f, f_d = log["state_t"], log["force_measured"], log["force_desired"][:, 0]
    on_path = t > 2.0
    # In contact all along the path, and tracking: the paper's own bound (Table 1: max
    # 12.35 N) holds with a wide margin even on these surfaces.
    assert f[on_path].min() > 5.0
    assert np.abs(f_d - f)[on_path].max() < 12.35
    assert metrics["position_error_max_mm"] < 1.47

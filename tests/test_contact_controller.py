"""The null-space contact controller in closed loop on a spring of known stiffness.

The probe presses on a flat surface through a linear point-contact spring, so the force
loop can be compared with its linear design model (eq. 19 + PT1 filter, see
ns_drake.control.force_loop_model): a wrong gain, sign or missing term in the law would
change the overshoot and settling time far beyond the tolerances used here.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.config import load_scenario
from ns_drake.control.force_loop_model import force_step_response, step_measures
from ns_drake.experiments import CONTACT, build, simulate
from ns_drake.experiments.tasks import TaskTrajectories

STEP_AT, DURATION, F0, F1 = 1.0, 2.6, 10.0, 20.0


def _force_step(stiffness: float, extra=()):
    scenario = load_scenario(
        "flat_contact",
        overrides=[
            f"duration_s={DURATION}",
            "sensor.noise_std_n=0",
            "sensor.noise_std_nm=0",
            f"environment.point_stiffness_n_m={stiffness}",
            *extra,
        ],
    )
    hold = PiecewisePolynomial(np.zeros((2, 1)))
    force = PiecewisePolynomial.ZeroOrderHold([0.0, STEP_AT, DURATION], np.array([[F0, F1, F1]]))
    task = TaskTrajectories("step", hold, force, DURATION, STEP_AT, DURATION)
    cd = build(CONTACT, scenario, task=task)
    out, log = simulate(cd)
    assert out.status == "ok"
    return cd, scenario, log


@pytest.fixture(scope="module")
def matched_run():
    return _force_step(1.0e4)


@pytest.mark.parametrize("stiffness", [1.0e4, 5.0e3])
def test_force_step_matches_the_designed_dynamics(stiffness, matched_run):
    cd, scenario, log = matched_run if stiffness == 1.0e4 else _force_step(stiffness)
    t = log["state_t"]
    f = -log["wrench_world"][:, 2]  # Compression: the tool pushes along -z.
    after = t >= STEP_AT
    overshoot, settling = step_measures(t[after], f[after], F0, F1)
    g = scenario.controller
    model = force_step_response(
        c=g.c,
        d=g.d,
        T=g.T,
        filter_s=g.force_filter_s,
        k=stiffness,
        f0=F0,
        f1=F1,
        duration_s=DURATION - STEP_AT,
        dissipation_s=scenario.environment.relaxation_time_s,
    )
    # Measured on this plant: k = c: 27.6% vs model 27.9%; k = c/2: 24.7%. The model has
    # a perfect servo and no one-step plant delay, hence the tolerance.
    assert abs(overshoot - model.overshoot) < 0.05, (overshoot, model.overshoot)
    assert abs(settling - model.settling_time_s) < 0.25 * model.settling_time_s, (
        settling,
        model.settling_time_s,
    )
    # Without its filter, eq. 26 with the zero of eq. 19 overshoots 10.5% (d = 1.2).
    bare = force_step_response(c=g.c, d=g.d, T=g.T, filter_s=0.0, k=g.c, f0=F0, f1=F1)
    assert abs(bare.overshoot - 0.105) < 0.005
    assert abs(f[-1] - F1) < 0.1


def test_position_and_force_velocities_are_orthogonal_along_the_run(matched_run):
    cd, _, log = matched_run
    L = cd.controller.diagnostics_layout()
    qx, qn = log["diagnostics"][:, L["qdot_x"]], log["diagnostics"][:, L["qdot_n"]]
    norms = np.linalg.norm(qx, axis=1) * np.linalg.norm(qn, axis=1)
    active = norms > 1e-12
    rel = np.abs(np.einsum("ij,ij->i", qx, qn))[active] / norms[active]
    assert active.sum() > 100
    assert rel.max() < 1e-9  # eq. 35


def test_position_task_is_held_while_the_force_steps(matched_run):
    cd, _, log = matched_run
    L = cd.controller.diagnostics_layout()
    e = log["diagnostics"][:, L["task_error"]]
    settled = log["state_t"] > 0.5
    assert np.linalg.norm(e[settled, 3:5], axis=1).max() < 5e-5  # in-plane, m
    assert np.linalg.norm(e[settled, :3], axis=1).max() < 1e-3  # attitude, rad
    assert np.all(log["diagnostics"][settled, L["k_n"]] > 0.01)

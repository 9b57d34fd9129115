"""Measures what the 4 kHz loop costs and prints one JSON object (issue 6's keys).

All figures are measured side by side in one run, since absolute times on shared machines
are noisy:

* ``controller_update_us``: one periodic update of each controller, evaluated through
  Drake (``EvalUniquePeriodicDiscreteUpdate`` after changing an input, so nothing is
  cached), for the contact controller and the multi-force controller in both priorities;
* ``diffik_update_us``: the same for Drake's DifferentialInverseKinematicsIntegrator (a
  C++ QP) at the same rate on the same plant;
* ``ligaments_update_us``: one evaluation of the four ligaments' forces;
* ``realtime_factor`` and ``plant_alone_ratio``: the full experiment diagram against the
  same station held by a constant joint command with the ligaments off (the plant-alone
  floor), both in contact, same duration;
* ``time_step_convergence``: the Table 1-3 measures against the plant time step.

    python scripts/benchmark.py [--out FILE.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from ns_drake._jit import HAVE_NUMBA
from ns_drake.config import load_scenario
from ns_drake.experiments import CONTACT, KNEE, build, run
from ns_drake.station.kinematics import solve_ik
from ns_drake.station.station import make_station


def _stats(samples_s: list[float]) -> dict[str, float]:
    us = np.asarray(samples_s) * 1e6
    return {"median": round(float(np.median(us)), 2), "p95": round(float(np.percentile(us, 95)), 2)}


def _time_periodic_update(system, context, perturb, n: int) -> list[float]:
    """Times EvalUniquePeriodicDiscreteUpdate; ``perturb(i)`` invalidates the cache first.

    The cost of the perturbation alone is measured and subtracted.
    """
    system.EvalUniquePeriodicDiscreteUpdate(context)
    base, full = [], []
    for i in range(n):
        t0 = time.perf_counter()
        perturb(i)
        t1 = time.perf_counter()
        system.EvalUniquePeriodicDiscreteUpdate(context)
        t2 = time.perf_counter()
        base.append(t1 - t0)
        full.append(t2 - t1)
    return full


def controller_costs(n: int) -> dict:
    out = {}
    cases = {
        "contact": (CONTACT, []),
        "multi_force_position": (KNEE, []),
        "multi_force_force": (KNEE, ["controller.priority=force"]),
    }
    for name, (spec, overrides) in cases.items():
        handles = build(spec, load_scenario(spec.scenario, overrides=overrides))
        ctrl = handles.controller
        context = ctrl.CreateDefaultContext()
        x0 = np.r_[handles.q0, np.zeros(6)]
        ctrl.get_robot_state_input_port().FixValue(context, x0)
        ctrl.get_wrench_measured_input_port().FixValue(context, np.r_[0.0, 0.0, -12.0, 0, 0, 0])
        ctrl.get_x_desired_input_port().FixValue(context, np.zeros(6))
        ctrl.get_xdot_desired_input_port().FixValue(context, np.zeros(6))
        m = ctrl.num_force_axes
        ctrl.get_f_desired_input_port().FixValue(context, np.full(m, 15.0))
        ctrl.get_fdot_desired_input_port().FixValue(context, np.zeros(m))
        ctrl.get_stop_input_port().FixValue(context, [0.0])
        # Discrete state groups in declaration order: 0 command, 1 force, 2 attitude.
        context.get_mutable_discrete_state(1).SetFromVector(
            np.r_[np.full(m, 12.0), np.zeros(context.get_discrete_state(1).size() - m)]
        )
        context.get_mutable_discrete_state(2).SetFromVector(np.eye(3).ravel())
        port = ctrl.get_robot_state_input_port()
        jitter = 1e-6 * np.sin(np.arange(n))

        def perturb(i, port=port, context=context, x0=x0, jitter=jitter):
            port.FixValue(context, x0 + jitter[i])

        samples = _time_periodic_update(ctrl, context, perturb, n)
        out[name] = _stats(samples)
    return out


def diffik_cost(n: int) -> dict:
    """Drake's DifferentialInverseKinematicsIntegrator at 4 kHz on the station's plant."""
    scenario = load_scenario("contact_logo")
    station = make_station(scenario)
    plant = station.plant
    params = DifferentialInverseKinematicsParameters(plant.num_positions(), plant.num_velocities())
    params.set_joint_velocity_limits(
        (plant.GetVelocityLowerLimits(), plant.GetVelocityUpperLimits())
    )
    h = 1.0 / scenario.controller.rate_hz
    diffik = DifferentialInverseKinematicsIntegrator(plant, station.tcp_frame, h, params)
    context = diffik.CreateDefaultContext()
    q0 = build(CONTACT, scenario).q0
    diffik.SetPositions(context, q0)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, station.rx90b, q0)
    X0 = station.tcp_frame.CalcPoseInWorld(plant_context)
    port = diffik.GetInputPort("X_AE_desired")
    port.FixValue(context, X0)
    if diffik.HasInputPort("use_robot_state"):
        diffik.GetInputPort("use_robot_state").FixValue(context, False)

    def perturb(i: int) -> None:
        port.FixValue(
            context, RigidTransform(X0.rotation(), X0.translation() + [1e-5 * (i % 7), 0, 0])
        )

    return _stats(_time_periodic_update(diffik, context, perturb, n))


def ligament_cost(n: int) -> dict:
    kd = build(KNEE, load_scenario("knee_flexion"))
    lig = kd.station.ligaments
    context = lig.CreateDefaultContext()
    plant = kd.station.plant
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, kd.station.rx90b, kd.q0)
    x0 = plant.GetPositionsAndVelocities(pc)
    port = lig.GetInputPort("plant_state")
    out_port = lig.GetOutputPort("spatial_forces")
    base, full = [], []
    for i in range(n):
        x = x0 + 1e-7 * np.sin(i)
        t0 = time.perf_counter()
        port.FixValue(context, x)
        t1 = time.perf_counter()
        out_port.Eval(context)
        t2 = time.perf_counter()
        base.append(t1 - t0)
        full.append(t2 - t1)
    return _stats(full)


def _plant_alone_wall(handles, duration: float, lift_ligaments: bool) -> float:
    """The same station, held at the start pose (pressed 3 mm into the surface)."""
    scenario = handles.station.scenario
    if lift_ligaments:
        ligs = scenario.ligaments
        off = {n: replace(getattr(ligs, n), enabled=False) for n in ("acl", "pcl", "mcl", "lcl")}
        scenario = replace(scenario, ligaments=replace(ligs, **off))
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    X_WT = station.tcp_frame.CalcPoseInWorld(_context_at(station, handles.q0)).multiply(
        RigidTransform([0.0, 0.0, 0.003])
    )  # tool z points into the surface
    q = solve_ik(station.plant, station.rx90b, station.tcp_frame, X_WT, handles.q0)
    source = builder.AddSystem(ConstantVectorSource(np.r_[q, np.zeros(6)]))
    builder.Connect(source.get_output_port(), station.GetInputPort("rx90b.desired_state"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    station.set_initial_state(simulator.get_mutable_context(), q)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def _context_at(station, q):
    context = station.plant.CreateDefaultContext()
    station.plant.SetPositions(context, station.rx90b, q)
    return context


def diagram_speed(duration: float) -> tuple[dict, dict]:
    ratio, rtf = {}, {}
    for name, spec in (("contact", CONTACT), ("knee", KNEE)):
        scenario = load_scenario(spec.scenario, overrides=[f"duration_s={duration}"])
        metrics, _, handles = run(spec, scenario)
        wall = metrics["wall_time_s"]
        floor = _plant_alone_wall(handles, duration, lift_ligaments=(name == "knee"))
        ratio[name] = round(wall / floor, 3)
        rtf[name] = round(metrics["sim_time_s"] / wall, 3)
    return ratio, rtf


def time_step_convergence(quick: bool) -> list[dict]:
    rows = []
    steps = (1e-3, 5e-4, 2.5e-4)
    contact_duration = 12.0 if quick else 0.0
    for h in steps:
        s = load_scenario(
            "contact_logo", overrides=[f"plant.time_step={h}", f"duration_s={contact_duration}"]
        )
        m = run(CONTACT, s).metrics
        k = load_scenario(
            "knee_flexion", overrides=[f"plant.time_step={h}"] + (["duration_s=8"] if quick else [])
        )
        mk = run(KNEE, k).metrics
        keys_c = [
            "position_error_max_mm",
            "position_error_mean_mm",
            "force_error_max_n",
            "force_error_mean_n",
        ]
        keys_k = [
            "rotation_error_max_deg",
            "rotation_error_mean_deg",
            "force_error_max_n",
            "force_error_mean_n",
            "force_error_rms_n",
        ]
        rows.append(
            {
                "time_step_s": h,
                "contact": {k_: round(float(m[k_]), 4) for k_ in keys_c},
                "contact_wall_s": round(m["wall_time_s"], 1),
                "knee": {k_: round(float(mk[k_]), 4) for k_ in keys_k},
                "knee_wall_s": round(mk["wall_time_s"], 1),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    parser.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    parser.add_argument("--skip-convergence", action="store_true")
    args = parser.parse_args(argv)
    n = 300 if args.quick else 4000
    result = {
        "numba": HAVE_NUMBA,
        "controller_update_us": controller_costs(n),
        "diffik_update_us": diffik_cost(n),
        "ligaments_update_us": ligament_cost(n),
    }
    ratio, rtf = diagram_speed(1.0 if args.quick else 6.0)
    result["plant_alone_ratio"] = ratio
    result["realtime_factor"] = rtf
    d = result["diffik_update_us"]["median"]
    result["diffik_over_controller"] = {
        k: round(d / v["median"], 2) for k, v in result["controller_update_us"].items()
    }
    if not args.skip_convergence:
        result["time_step_convergence"] = time_step_convergence(args.quick)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

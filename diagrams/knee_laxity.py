"""Knee laxity tests (issue #10): drawer, shift and compression at set flexion angles.

At each flexion angle (default 0, 30, 60 deg) the RX90B holds the flexion by position
control and ramps a load 0 -> 100 N -> 0 along one anatomical axis of the tibia
(anterior drawer, posterior drawer, medial / lateral shift, compression), holding the
other shear component at 0 N and a 20 N compressive preload by null-space force control
(ns_drake.laxity). It records the tibio-femoral translation against the load (the
laxity curve) and the constraint forces, for the intact knee (scenario ``knee_laxity``)
and the ACL-deficient one (``knee_laxity_acl_deficient``). One simulation per knee and
test axis; ``--jobs`` runs them in parallel worker processes.

Writes DIR/metrics.json (``laxity``: one entry per knee, angle and axis; ``status``;
``acl_deficiency``: anterior translation of both knees at the same load), a
load-displacement figure per angle (DIR/laxity_<angle>deg.png) and per run
DIR/<knee>/<axis>/{metrics.json, log.npz, scenario.yaml, timeline.png}.

The pure zero version (no compressive preload; the robot applies only the test load):
``--set task.force_min_n=0 --set safety.contact_loss_s=0`` (the safety monitor's contact
supervision looks for a force above its threshold, which a zero-force run never has).

    python diagrams/knee_laxity.py [--knee intact|acl_deficient|both]
        [--axes anterior posterior medial lateral compression] [--angles 0 30 60]
        [--ramp-s 4] [--jobs N] [--out DIR] [--duration S] [--meshcat]
        [--record FILE.html] [--set key=value ...] [--scenario FILE.yaml]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ns_drake.config.scenario import Scenario
from ns_drake.experiments import laxity
from ns_drake.experiments.laxity import AXES, LaxityJob, LaxityProtocol
from ns_drake.sim import runner

KNEES = {"intact": "knee_laxity", "acl_deficient": "knee_laxity_acl_deficient"}
COLORS = {"intact": "C0", "acl_deficient": "C3"}
# Signals of each run copied into DIR/log.npz.
COMBINED_SIGNALS = (
    "state_t",
    "tibia_translation_mm",
    "knee_translation_K",
    "flexion_rad",
    "force_measured",
    "force_desired",
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    runner.add_common_arguments(parser, "knee_laxity")
    parser.add_argument("--knee", choices=[*KNEES, "both"], default="both")
    parser.add_argument(
        "--axes", nargs="+", choices=list(AXES), default=list(AXES), help="test axes"
    )
    parser.add_argument(
        "--angles", nargs="+", type=float, default=[0.0, 30.0, 60.0], help="flexion [deg]"
    )
    parser.add_argument("--ramp-s", type=float, default=4.0, help="load ramp duration [s]")
    parser.add_argument("--hold-s", type=float, default=0.5, help="hold at the peak [s]")
    parser.add_argument("--jobs", type=int, default=1, help="parallel worker processes")
    return parser.parse_args(argv)


def make_jobs(args: argparse.Namespace) -> list[LaxityJob]:
    """One job per knee and test axis; a bad input exits 2 before anything runs."""
    knees = list(KNEES) if args.knee == "both" else [args.knee]
    jobs = []
    for knee in knees:
        scenario = runner.scenario_from_args(args, KNEES[knee])
        for axis in args.axes:
            try:
                protocol = laxity.protocol_from_scenario(
                    scenario,
                    axis,
                    angles_deg=args.angles,
                    ramp_s=args.ramp_s,
                    hold_s=args.hold_s,
                )
            except ValueError as e:
                print(f"error: {e}", file=sys.stderr)
                raise SystemExit(2) from None
            jobs.append(LaxityJob(scenario, protocol, {"knee": knee}))
    if args.jobs < 1:
        print(f"error: --jobs {args.jobs}: need at least 1", file=sys.stderr)
        raise SystemExit(2)
    return jobs


def run_all(args: argparse.Namespace, jobs: list[LaxityJob]) -> list[tuple[dict, dict]]:
    """Runs the jobs here (live Meshcat, a recording, or --jobs 1) or in worker processes."""
    watched = args.meshcat or args.record is not None
    if watched or args.jobs == 1 or len(jobs) == 1:
        results = []
        for job in jobs:
            meshcat = runner.make_meshcat(args)
            record = None
            if args.record is not None:
                tag = f"{job.extra['knee']}_{job.protocol.axis}"
                record = args.record.with_name(f"{args.record.stem}_{tag}{args.record.suffix}")
            metrics, log, _ = laxity.run_laxity(
                job.scenario,
                job.protocol,
                meshcat=meshcat,
                record=record,
                progress=not args.no_progress,
            )
            metrics.update(job.extra)
            results.append((metrics, log))
            report_run(metrics)
            runner.wait_for_user(meshcat, args)
        return results
    # Each worker builds its own diagram from the pickled scenario; "spawn" keeps Drake's
    # threads and the parent's state out of the children.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=context) as pool:
        results = list(pool.map(laxity.run_job, jobs))
    for metrics, _ in results:
        report_run(metrics)
    return results


def report_run(metrics: dict) -> None:
    print(
        f"{metrics['knee']:>13} {metrics['axis']:>11}: status {metrics['status']}, "
        f"{metrics['sim_time_s']:.1f} s simulated in {metrics['wall_time_s']:.1f} s",
        flush=True,
    )


def translation_at(entry: dict, load: float) -> float:
    """Translation [mm] on an entry's loading curve at ``load`` [N] (NaN beyond it)."""
    levels = np.asarray(entry["curve"]["load_n"], dtype=float)
    x = np.asarray(entry["curve"]["translation_mm"], dtype=float)
    ok = np.isfinite(x)
    if not np.any(ok) or load > levels[ok][-1] + 1e-9:
        return math.nan
    return float(np.interp(load, levels[ok], x[ok]))


def acl_deficiency(entries: list[dict]) -> list[dict]:
    """Anterior translation of the intact and the ACL-deficient knee at the same load.

    The load is the largest one both reached on their loading curves (the ACL-deficient
    knee may have hit the displacement limit first), rounded down to a curve sample.
    """
    out = []
    by_key = {(e["knee"], e["axis"], e["flexion_deg"]): e for e in entries}
    for (knee, axis, angle), intact in sorted(by_key.items()):
        deficient = by_key.get(("acl_deficient", axis, angle))
        if knee != "intact" or axis != "anterior" or deficient is None:
            continue
        levels = [
            lv
            for lv, a, b in zip(
                intact["curve"]["load_n"],
                intact["curve"]["translation_mm"],
                deficient["curve"]["translation_mm"],
                strict=True,
            )
            if a is not None and b is not None and np.isfinite(a) and np.isfinite(b)
        ]
        if not levels:
            continue
        load = max(levels)
        a, b = translation_at(intact, load), translation_at(deficient, load)
        out.append(
            {
                "flexion_deg": angle,
                "load_n": load,
                "intact_translation_mm": a,
                "acl_deficient_translation_mm": b,
                "ratio": b / a if a > 0 else math.nan,
            }
        )
    return out


def write_run(out: Path, metrics: dict, log: dict, scenario: Scenario) -> None:
    runner.write_results(out, metrics, log, scenario)
    plot_timeline(
        out / "timeline.png", log, laxity.protocol_from_dict(metrics["protocol"]), metrics
    )


def _jsonable(value: Any) -> Any:
    """JSON has no NaN: a measure that could not be taken is written as null."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    jobs = make_jobs(args)
    start = time.perf_counter()
    results = run_all(args, jobs)
    entries, runs = [], []
    for job, (metrics, log) in zip(jobs, results, strict=True):
        knee, axis = metrics["knee"], metrics["axis"]
        write_run(args.out / knee / axis, metrics, log, job.scenario)
        entries += [{"knee": knee, **e} for e in metrics["laxity"]]
        runs.append(
            {k: metrics[k] for k in ("knee", "axis", "status", "sim_time_s", "wall_time_s")}
        )
    failed = [r for r in runs if r["status"] != "ok"]
    summary = {
        "laxity": entries,
        "acl_deficiency": acl_deficiency(entries),
        "runs": runs,
        "protocol": {k: v for k, v in asdict(jobs[0].protocol).items() if k != "axis"},
        "wall_time_s": time.perf_counter() - start,
        "status": "ok"
        if not failed
        else f"{failed[0]['knee']}/{failed[0]['axis']}: {failed[0]['status']}",
    }
    args.out.mkdir(parents=True, exist_ok=True)
    # DIR/log.npz holds the laxity signals of every run ("<knee>/<axis>/<signal>"); the
    # full logs are in DIR/<knee>/<axis>/log.npz.
    combined = {
        f"{m['knee']}/{m['axis']}/{key}": log[key]
        for m, log in results
        for key in COMBINED_SIGNALS
        if key in log
    }
    np.savez_compressed(args.out / "log.npz", **combined)
    text = json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n"
    (args.out / "metrics.json").write_text(text)
    for angle in args.angles:
        plot_angle(args.out, float(angle), results)
    print(format_table(entries))
    for c in summary["acl_deficiency"]:
        print(
            f"ACL deficiency at {c['flexion_deg']:g} deg, {c['load_n']:.0f} N anterior: "
            f"{c['intact_translation_mm']:.2f} mm intact -> "
            f"{c['acl_deficient_translation_mm']:.2f} mm ACL-deficient"
        )
    print(f"status {summary['status']}; wall time {summary['wall_time_s']:.0f} s")
    return 0


def format_table(entries: list[dict]) -> str:
    head = (
        f"{'knee':>13} {'axis':>11} {'flex':>5} {'load N':>7} {'transl mm':>9} "
        f"{'N/mm':>6} {'constr RMS N':>12} {'limited':>7}"
    )
    lines = [head, "-" * len(head)]
    for e in entries:
        lines.append(
            f"{e['knee']:>13} {e['axis']:>11} {e['flexion_deg']:>5.0f} {e['load_n']:>7.1f} "
            f"{e['translation_mm']:>9.2f} {e['stiffness_at_load_n_per_mm']:>6.1f} "
            f"{e['constraint_force_rms_n']:>12.2f} {str(e['limited']):>7}"
        )
    return "\n".join(lines)


def _pyplot():  # matplotlib.pyplot, imported late so the Agg backend is set first
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_angle(out: Path, angle: float, results: list[tuple[dict, dict]]) -> None:
    """Load against tibial translation at one flexion angle: a panel per test axis, both
    knees in each, loading and unloading (the loop between them: friction, ligament
    damping and the force loop's lag)."""
    plt = _pyplot()
    axes_run = sorted({m["axis"] for m, _ in results}, key=list(AXES).index)
    fig, panels = plt.subplots(1, len(axes_run), figsize=(4.2 * len(axes_run), 4.0), squeeze=False)
    for panel, axis in zip(panels[0], axes_run, strict=True):
        for metrics, log in results:
            if metrics["axis"] != axis:
                continue
            protocol = laxity.protocol_from_dict(metrics["protocol"])
            _, windows = laxity.make_laxity_task(protocol)
            for w in windows:
                if w.flexion_deg != angle:
                    continue
                t = log["state_t"]
                inside = (t >= w.t_ramp_start) & (t <= w.t_ramp_end)
                if not np.any(inside):
                    continue
                x = log["tibia_translation_mm"]
                x0 = np.mean(x[(t >= w.t_ramp_start - 0.1) & (t <= w.t_ramp_start)])
                slot = AXES[axis].index
                base = protocol.preload_n if slot == 2 else 0.0
                panel.plot(
                    x[inside] - x0,
                    log["force_measured"][inside, slot] - base,
                    color=COLORS.get(metrics["knee"], "k"),
                    lw=1.0,
                    label=metrics["knee"].replace("_", "-"),
                )
        panel.set_title(f"{axis}, {angle:g} deg flexion")
        panel.set_xlabel(f"tibial translation, {axis} [mm]")
        panel.set_ylabel(f"{axis} load on the tibia [N]")
        panel.grid(alpha=0.3)
        if panel.lines:
            panel.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out / f"laxity_{angle:g}deg.png", dpi=110)
    plt.close(fig)


def plot_timeline(path: Path, log: dict, protocol: LaxityProtocol, metrics: dict) -> None:
    """Forces (desired dashed), tibial translation, flexion and ligament tensions."""
    plt = _pyplot()
    t = log["state_t"]
    labels = laxity.axis_labels(protocol.axis)
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for i, name in enumerate(labels):
        ax[0].plot(t, log["force_desired"][:, i], "--", color=f"C{i}", lw=1.0)
        ax[0].plot(t, log["force_measured"][:, i], color=f"C{i}", lw=0.6, label=name)
    ax[0].set_ylabel("force slot [N]\n(dashed: desired)")
    ax[0].legend(loc="upper left")
    ax[0].set_title(f"{metrics['knee']}: {protocol.axis} laxity, status {metrics['status']}")
    p = -1e3 * log["knee_translation_K"]
    for i, name in enumerate(("anterior", "medial", "proximal")):
        ax[1].plot(t, p[:, i], color=f"C{i}", lw=1.0, label=name)
    ax[1].set_ylabel("tibia rel. femur [mm]")
    ax[1].legend(loc="upper left")
    ax[2].plot(t, np.degrees(log["pose_desired"][:, 0]), "k--", lw=1.0)
    ax[2].plot(t, np.degrees(log["flexion_rad"]), "C0", lw=1.0)
    ax[2].set_ylabel("flexion [deg]")
    n = log["ligaments"].shape[1] // 3
    for i, name in enumerate(("ACL", "PCL", "MCL", "LCL")[:n]):
        ax[3].plot(log["ligaments_t"], log["ligaments"][:, 2 * n + i], lw=1.0, label=name)
    ax[3].set_ylabel("ligament tension [N]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())

"""Knee laxity tests (issue #10): drawer, shift and compression at set flexion angles.

At each flexion angle (``laxity.angles_deg``, default 0, 30, 60 deg) the RX90B holds the
flexion by position control and ramps a load 0 -> ``laxity.load_n`` -> 0 along one
anatomical axis of the tibia (anterior drawer, posterior drawer, medial / lateral shift,
compression), holding the other shear component at 0 N and a ``laxity.preload_n``
compressive preload by null-space force control (ns_drake.experiments.laxity). It records
the tibio-femoral translation against the load (the laxity curve) and the constraint
forces, for the intact knee (scenario ``knee_laxity``) and the ACL-deficient one
(``knee_laxity_acl_deficient``).

One trial of the study runner (ns_drake.studies) per knee and test axis: on an embedded
Dask LocalCluster of ``--workers`` processes (``--jobs`` is the same flag) or
``--scheduler``; with ``--meshcat`` or ``--record`` in this process, one after the other.
Each worker writes its run's folder; ``DIR/results.csv`` lists the finished runs, so a
re-run with the same settings only redraws (``--fresh`` runs them again).

Writes DIR/metrics.json (``laxity``: one entry per knee, angle and axis; ``status``;
``acl_deficiency``: anterior translation of both knees at the same load), DIR/log.npz (the
laxity signals of every run), a load-displacement figure per angle
(DIR/laxity_<angle>deg.png) and per run DIR/<knee>/<axis>/{metrics.json, log.npz,
scenario.yaml, timeline.png}.

The protocol is the scenario's ``laxity:`` section: ``--set laxity.angles_deg=[0,30]``,
``--set laxity.ramp_s=4``, ``--set laxity.hold_s=0.5``, ``laxity.load_n``, ... The pure
zero version (no compressive preload; the robot applies only the test load):
``--set laxity.preload_n=0 --set safety.contact_loss_s=0`` (the safety monitor's contact
supervision looks for a force above its threshold, which a zero-force run never has).

    python diagrams/knee_laxity.py [--knee intact|acl_deficient|both]
        [--axes anterior posterior medial lateral compression] [--workers N]
        [--scheduler tcp://H:P] [--fresh] [--out DIR] [--duration S] [--meshcat]
        [--record FILE.html] [--set key=value ...] [--scenario FILE.yaml]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from ns_drake import sim
from ns_drake.config import LaxityConfig, ScenarioError
from ns_drake.experiments import get_experiment
from ns_drake.experiments.laxity import AXES, axis_labels, make_laxity_task
from ns_drake.studies.cli import add_study_arguments, check_study_arguments
from ns_drake.studies.plots import pyplot, save_figure
from ns_drake.studies.results import finite_float
from ns_drake.studies.runner import RunReport
from ns_drake.studies.runs import load_run, missing_run, run_folder, run_script_trials
from ns_drake.studies.trials import Trial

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
    sim.add_common_arguments(parser, "knee_laxity")
    parser.add_argument("--knee", choices=[*KNEES, "both"], default="both")
    parser.add_argument(
        "--axes", nargs="+", choices=list(AXES), default=list(AXES), help="test axes"
    )
    add_study_arguments(parser, 1)
    return parser.parse_args(argv)


def make_trials(args: argparse.Namespace) -> list[Trial]:
    """One trial per knee and test axis; a bad input exits 2 before anything runs."""
    if any(s.partition("=")[0].strip() == "laxity.axis" for s in args.set):
        sim.exit_with_error("laxity.axis: the test axes are given by --axes")
    scenario_file = check_study_arguments(args)
    knees = list(KNEES) if args.knee == "both" else [args.knee]
    spec = get_experiment("laxity")
    trials = []
    for knee in knees:
        for axis in dict.fromkeys(args.axes):
            trial = Trial(
                "laxity",
                params=(("laxity.axis", axis),),
                seed=None,
                duration_s=args.duration,
                sets=tuple(args.set),
                scenario_name=KNEES[knee],
                scenario_file=scenario_file,
                labels=(("knee", knee), ("axis", axis)),
            )
            try:
                kind = trial.scenario().controller.kind
            except ScenarioError as e:
                sim.exit_with_error(str(e))
            if spec.controller_kinds and kind not in spec.controller_kinds:
                allowed = ", ".join(spec.controller_kinds)
                sim.exit_with_error(f"controller.kind: {kind!r}: the laxity test uses {allowed}")
            trials.append(trial)
    return trials


def report_run(trial: Trial, row: dict) -> None:
    print(
        f"{trial.label('knee'):>13} {trial.label('axis'):>11}: status {row['status']}, "
        f"{finite_float(row.get('sim_time_s')):.1f} s simulated in "
        f"{finite_float(row.get('wall_time_s')):.1f} s",
        flush=True,
    )


def run_all(args: argparse.Namespace, trials: list[Trial]) -> tuple[RunReport, set[str]]:
    """Runs what is not finished yet (everything when watched); returns the rows and the
    ids of the trials that ran now."""
    ran: set[str] = set()

    def on_row(trial: Trial, row: dict) -> None:
        ran.add(trial.trial_id)
        report_run(trial, row)

    report = run_script_trials(args, trials, desc="laxity", on_row=on_row)
    return report, ran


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


def protocol_of(metrics: dict) -> LaxityConfig:
    """The protocol a run's metrics.json records."""
    return LaxityConfig(**metrics["protocol"])


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    trials = make_trials(args)
    first = trials[0].scenario()
    start = time.perf_counter()
    report, ran = run_all(args, trials)
    entries, runs, results = [], [], []
    for trial in trials:
        knee, axis = trial.label("knee"), trial.label("axis")
        if missing_run(args.out, trial):  # it raised: an error row, no folder
            runs.append({"knee": knee, "axis": axis, "status": report.row(trial)["status"]})
            continue
        metrics, log = load_run(args.out, trial)
        results.append((metrics, log))
        timeline = run_folder(args.out, trial) / "timeline.png"
        if trial.trial_id in ran or not timeline.exists():
            plot_timeline(timeline, log, protocol_of(metrics), metrics)
        entries += [{"knee": knee, **e} for e in metrics["laxity"]]
        runs.append(
            {k: metrics[k] for k in ("knee", "axis", "status", "sim_time_s", "wall_time_s")}
        )
    failed = [r for r in runs if r["status"] != "ok"]
    summary = {
        "laxity": entries,
        "acl_deficiency": acl_deficiency(entries),
        "runs": runs,
        "protocol": {k: v for k, v in dataclasses.asdict(first.laxity).items() if k != "axis"},
        "wall_time_s": time.perf_counter() - start,
        "status": "ok"
        if not failed
        else f"{failed[0]['knee']}/{failed[0]['axis']}: {failed[0]['status']}",
    }
    # DIR/log.npz holds the laxity signals of every run ("<knee>/<axis>/<signal>"); the
    # full logs are in DIR/<knee>/<axis>/log.npz.
    combined = {
        f"{m['knee']}/{m['axis']}/{key}": log[key]
        for m, log in results
        for key in COMBINED_SIGNALS
        if key in log
    }
    sim.atomic_write(args.out / "log.npz", lambda f: np.savez_compressed(f, **combined), "wb")
    sim.write_json(args.out / "metrics.json", summary)
    for angle in first.laxity.angles_deg:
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
            f"{e['knee']:>13} {e['axis']:>11} {finite_float(e['flexion_deg']):>5.0f} "
            f"{finite_float(e['load_n']):>7.1f} {finite_float(e['translation_mm']):>9.2f} "
            f"{finite_float(e['stiffness_at_load_n_per_mm']):>6.1f} "
            f"{finite_float(e['constraint_force_rms_n']):>12.2f} {str(e['limited']):>7}"
        )
    return "\n".join(lines)


def plot_angle(out: Path, angle: float, results: list[tuple[dict, dict]]) -> None:
    """Load against tibial translation at one flexion angle: a panel per test axis, both
    knees in each, loading and unloading (the loop between them: friction, ligament
    damping and the force loop's lag)."""
    plt = pyplot()
    axes_run = sorted({m["axis"] for m, _ in results}, key=list(AXES).index)
    if not axes_run:
        return
    fig, panels = plt.subplots(1, len(axes_run), figsize=(4.2 * len(axes_run), 4.0), squeeze=False)
    for panel, axis in zip(panels[0], axes_run, strict=True):
        for metrics, log in results:
            if metrics["axis"] != axis:
                continue
            protocol = protocol_of(metrics)
            for w in make_laxity_task(protocol).windows:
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
    save_figure(fig, out / f"laxity_{angle:g}deg.png", dpi=110)


def plot_timeline(path: Path, log: dict, protocol: LaxityConfig, metrics: dict) -> None:
    """Forces (desired dashed), tibial translation, flexion and ligament tensions."""
    plt = pyplot()
    t = log["state_t"]
    labels = axis_labels(protocol.axis)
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
    save_figure(fig, path, dpi=100)


# The guard is required, not style: Dask starts its workers with multiprocessing "spawn",
# which re-imports this file in every worker process.
if __name__ == "__main__":
    raise SystemExit(main())

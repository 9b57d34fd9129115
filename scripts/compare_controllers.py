"""Every controller kind on both experiments, with the same trajectories, noise and seed.

For each experiment (contact logo, knee flexion) and each ``controller.kind``
(null_space, raibert_craig, fisher_mujtaba, tactile_motion, admittance):

1. **fair tuning** (skipped with ``--no-tune``): the same six candidate gain sets for every
   kind, each relative to the experiment's paper gains: as published; T x 0.5; T x 2;
   c x 0.5; c x 2; task (position and orientation) gains x 2. All laws take their
   force-loop gains from (c, d, T) (the admittance's mass and damping too,
   ``admittance_defaults``), so the set spans each law's speed and its position
   stiffness with the same budget. Each candidate runs a SHORT prefix of the task
   (``--tune-duration``, default 8 s of each: the 2 s lead-in and the first edges) and is scored by

       score = force_error_mean / paper's + position_error_mean / paper's

   (paper: Table 1, 2.53 N and 0.35 mm, for the contact task; Table 2, 2.29 N and
   0.15 deg, for the knee), i.e. both measures in units of the paper's result. A run that
   ends in a safe stop or without a finite measure scores infinity. The lowest score wins.
2. **full run** with the winning gains (``--duration``: S for every experiment, or
   ``contact=S,knee=S`` per experiment; an experiment left out runs its whole task).
3. **force step** on the flat point-contact probe (``flat_contact``, sensor noise off,
   paper contact gains for every kind): position held, force 10 -> 20 N; the in-plane
   position error it causes is the closed-loop face of the coupling of eq. 31-32.

Every simulation is a trial of the study runner (``ns_drake.studies``: an embedded Dask
LocalCluster of ``--workers`` processes, or ``--scheduler``), see
``ns_drake.studies.comparison``. Writes ``OUT/<experiment>/<kind>.json`` (gains chosen,
tuning table, metrics, coupling summary), ``OUT/<experiment>/<kind>_series.npz`` (error
and coupling time series), ``OUT/table.md`` (every measure of every run) and figures:
``<experiment>_errors.png`` (force and position error over time per controller),
``<experiment>_coupling.png`` (eq. 32 vs eq. 34 on the null-space run's configurations and
velocities, and each controller's own force-to-position crosstalk |S_x J qdot_n| along its
run) and ``force_step.png``. Each finished simulation is a row of ``OUT/results.csv``
(series in ``OUT/trials/``), so an interrupted comparison resumes where it stopped (runs
that ended in an error are retried); ``--fresh`` runs everything again.

    python scripts/compare_controllers.py [--out results/compare] [--duration S|contact=S,...]
        [--experiments contact,knee] [--kinds null_space,admittance,...] [--no-tune]
        [--tune-duration S] [--workers N | --jobs N | --scheduler tcp://H:P] [--fresh]
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

# The repository root on the path, so the script runs from a checkout without installing.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ns_drake.config import ScenarioError, load_scenario  # noqa: E402
from ns_drake.control import factory  # noqa: E402
from ns_drake.experiments.metrics import PAPER_TABLE1, PAPER_TABLE2  # noqa: E402
from ns_drake.sim.results import atomic_write, write_json  # noqa: E402
from ns_drake.studies.cli import add_cluster_arguments  # noqa: E402
from ns_drake.studies.comparison import (  # noqa: E402
    CANDIDATES,
    EXPERIMENTS,
    STEP_S,
    candidate_overrides,
    case_trial,
    comparison_trial,
    save_series,
    score,
    series_path,
    step_trial,
)
from ns_drake.studies.plots import pyplot, save_figure  # noqa: E402
from ns_drake.studies.results import RESULTS_CSV, ResultsStore  # noqa: E402
from ns_drake.studies.runner import Cluster, run_trials  # noqa: E402
from ns_drake.studies.trials import Trial, measures  # noqa: E402

_CASE_SERIES = ("t", "force_error", "position_error", "coupling_t", "crosstalk")
_STEP_SERIES = ("t", "force", "error_t", "position_error_mm")


def parse_durations(text: str | None, experiments: list[str]) -> dict[str, float | None]:
    """``S`` (every experiment) or ``contact=S,knee=S``; None = the whole task."""
    out: dict[str, float | None] = {e: None for e in experiments}
    if text is None:
        return out
    if "=" not in text:
        items = [(e, text) for e in experiments]
    else:
        items = [tuple(part.split("=", 1)) for part in text.split(",") if part.strip()]
    for e, value in items:
        e = e.strip()
        if e not in EXPERIMENTS:
            raise ValueError(f"{e!r} is not one of {', '.join(EXPERIMENTS)}")
        seconds = float(value)
        if not seconds > 0 or not math.isfinite(seconds):
            raise ValueError(f"{e} duration must be a positive number of seconds, got {value}")
        if e in out:
            out[e] = seconds
    return out


def load_series(series_dir: Path, trial: Trial, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The series a trial wrote; empty ones for a trial that ended in an error."""
    path = series_path(series_dir, trial)
    if not path.exists():
        return {k: np.zeros(0) for k in names}
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1e4 else f"{value:.3e}"
    return str(value)


def _experiment_table(experiment: str, by_kind: dict) -> list[str]:
    pos = "position_error" if experiment == "contact" else "rotation_error"
    unit = "mm" if experiment == "contact" else "deg"
    label = "pos. err" if experiment == "contact" else "rot. err"
    paper = PAPER_TABLE1 if experiment == "contact" else PAPER_TABLE2
    lines = [f"## {experiment} ({EXPERIMENTS[experiment].scenario})", ""]
    header = [
        "controller",
        "gains",
        "status",
        f"{label} max [{unit}]",
        f"{label} mean [{unit}]",
        "force err max [N]",
        "force err mean [N]",
        "force err RMS [N]",
        "force max [N]",
        "crosstalk RMS",
        "crosstalk max",
        "score",
        "sim / wall [s]",
    ]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    crosstalk_unit = ""
    for kind, r in by_kind.items():
        m = r["metrics"]
        crosstalk_unit = m.get("crosstalk_unit", "")
        row = [kind, r["candidate"], str(m.get("status"))]
        row += [_fmt(m.get(f"{pos}_{s}_{unit}")) for s in ("max", "mean")]
        keys = ("error_max", "error_mean", "error_rms", "measured_max")
        row += [_fmt(m.get(f"force_{k}_n")) for k in keys]
        row += [_fmt(m.get("crosstalk_rms")), _fmt(m.get("crosstalk_max")), _fmt(r["score"])]
        row.append(f"{_fmt(m.get('sim_time_s'))} / {_fmt(m.get('wall_time_s'))}")
        lines.append("| " + " | ".join(row) + " |")
    paper_row = ["paper (null space)", "paper", "", _fmt(paper.get(f"{pos}_max_{unit}"))]
    paper_row += [_fmt(paper.get(f"{pos}_mean_{unit}")), _fmt(paper["force_error_max_n"])]
    paper_row += [_fmt(paper["force_error_mean_n"]), _fmt(paper.get("force_error_rms_n"))]
    paper_row += ["", "", "", "", ""]
    lines.append("| " + " | ".join(paper_row) + " |")
    lines += [
        "",
        f"crosstalk: |S_x J qdot_n|, the position-row velocity caused by the force loop, "
        f"in {crosstalk_unit}, over the task window.",
    ]
    ns = by_kind.get("null_space", {}).get("metrics", {})
    if "eq32_median_abs" in ns:
        lines += [
            f"On the null-space run's own configurations and velocities: eq. 32 "
            f"(Fisher-Mujtaba split) |cos| median {_fmt(ns['eq32_median_abs'])}, max "
            f"{_fmt(ns['eq32_max_abs'])}; eq. 34 max {_fmt(ns['eq34_max_abs'])}; "
            f"eq. 35 max {_fmt(ns['eq35_max_abs'])}.",
        ]
    tuned = [k for k, r in by_kind.items() if r["tuning"]]
    if tuned:
        lines += ["", "Tuning scores (short runs; lower is better):", ""]
        names = [c[0] for c in CANDIDATES]
        lines += ["| controller | " + " | ".join(names) + " |", "|" + "---|" * (1 + len(names))]
        for kind in tuned:
            scores = {t["candidate"]: t["score"] for t in by_kind[kind]["tuning"]}
            lines.append(f"| {kind} | " + " | ".join(_fmt(scores.get(n)) for n in names) + " |")
    return [*lines, ""]


def write_table(out: Path, results: dict, steps: dict, notes: list[str]) -> None:
    lines = ["# Controller comparison", "", *notes, ""]
    for experiment, by_kind in results.items():
        lines += _experiment_table(experiment, by_kind)
    if steps:
        lines += [
            "## Force step 10 -> 20 N on the flat probe (noise off, paper contact gains)",
            "",
            "| controller | status | peak in-plane position error in 0.5 s after the step [mm] |",
            "|---|---|---|",
        ]
        for kind, s in steps.items():
            lines.append(f"| {kind} | {s['status']} | {_fmt(s['peak_mm'])} |")
        lines.append("")
    text = "\n".join(lines)
    atomic_write(out / "table.md", lambda f: f.write(text))


def plot_errors(out: Path, experiment: str, by_kind: dict) -> None:
    plt = pyplot()
    unit = "mm" if experiment == "contact" else "deg"
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for kind, r in by_kind.items():
        s = r["series"]
        axes[0].plot(s["t"], s["force_error"], lw=0.8, label=kind)
        axes[1].plot(s["t"], s["position_error"], lw=0.8, label=kind)
    axes[0].set_ylabel("force error [N]")
    axes[1].set_ylabel(f"{'position' if unit == 'mm' else 'rotation'} error [{unit}]")
    axes[1].set_xlabel("t [s]")
    axes[1].set_yscale("symlog", linthresh=1e-3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{experiment}: errors over time")
    fig.tight_layout()
    save_figure(fig, out / f"{experiment}_errors.png", dpi=110)


def plot_coupling(out: Path, experiment: str, by_kind: dict) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    ns = by_kind.get("null_space", {}).get("series", {})
    if "eq32" in ns:
        t = ns["coupling_t"]
        tiny = 1e-18  # |.| on a log axis; exact zeros drawn at the floor
        axes[0].semilogy(t, np.abs(ns["eq32"]) + tiny, lw=0.8, label="eq. 32 (S_f J)^T")
        axes[0].semilogy(t, np.abs(ns["eq34"]) + tiny, lw=0.8, label="eq. 34 N_x J^T")
        axes[0].semilogy(t, np.abs(ns["eq35"]) + tiny, lw=0.8, label="eq. 35 (joint)")
        axes[0].legend(loc="lower right", fontsize=8)
    axes[0].set_ylabel("|dot product| / norms")
    axes[0].set_title(
        f"{experiment}: both splits on the null-space run's configurations and velocities"
    )
    for kind, r in by_kind.items():
        s = r["series"]
        axes[1].semilogy(s["coupling_t"], s["crosstalk"] + 1e-18, lw=0.8, label=kind)
    rows = "in-plane [mm/s]" if experiment == "contact" else "rotations [deg/s]"
    axes[1].set_ylabel("|S_x J qdot_n| " + rows)
    axes[1].set_xlabel("t [s]")
    axes[1].set_title("each controller's force-loop velocity on its position rows")
    axes[1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / f"{experiment}_coupling.png", dpi=110)


def plot_steps(out: Path, steps: dict) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for kind, s in steps.items():
        axes[0].plot(s["t"], s["force"], lw=0.9, label=kind)
        axes[1].plot(s["error_t"], s["position_error_mm"], lw=0.9, label=kind)
    axes[0].set_ylabel("normal force [N]")
    axes[1].set_ylabel("in-plane position error [mm]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("force step 10 -> 20 N on the flat probe, position held")
    fig.tight_layout()
    save_figure(fig, out / "force_step.png", dpi=110)


def parse_args(argv: list[str] | None) -> tuple[argparse.Namespace, dict[str, float | None]]:
    """The flags; a bad one exits 2 with one line before anything runs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results") / "compare")
    parser.add_argument(
        "--duration",
        default=None,
        help="full-run length [s]: S, or contact=S,knee=S (missing: the whole task)",
    )
    parser.add_argument("--experiments", default="contact,knee")
    parser.add_argument("--kinds", default=",".join(factory.KINDS))
    parser.add_argument("--no-tune", action="store_true", help="paper gains for every kind")
    parser.add_argument("--tune-duration", type=float, default=None, help="tuning run [s]")
    add_cluster_arguments(parser, 1)
    parser.add_argument("--fresh", action="store_true", help="run finished simulations again")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    args.experiments = [e.strip() for e in args.experiments.split(",") if e.strip()]
    args.kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    for e in args.experiments:
        if e not in EXPERIMENTS:
            parser.error(f"--experiments: {e!r} is not one of {', '.join(EXPERIMENTS)}")
    for k in args.kinds:
        if k not in factory.KINDS:
            parser.error(f"--kinds: {k!r} is not one of {', '.join(factory.KINDS)}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers {args.workers}: expected a whole number >= 1")
    try:
        durations = parse_durations(args.duration, args.experiments)
    except ValueError as err:
        parser.error(f"--duration: {err}")
    return args, durations


def main(argv: list[str] | None = None) -> int:
    args, durations = parse_args(argv)
    try:
        for e in args.experiments:
            for _, factors in CANDIDATES:
                load_scenario(EXPERIMENTS[e].scenario, overrides=candidate_overrides(e, factors))
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = args.out
    start = time.perf_counter()
    series_dir = out / "trials"
    store = ResultsStore(out / RESULTS_CSV)
    # Workers write the series themselves: an absolute path, whatever their cwd.
    fn = functools.partial(comparison_trial, series_dir=str(series_dir.resolve()))

    def rerun(trial: Trial, row: dict) -> bool:  # --fresh, or the series file is gone
        series = trial.label("phase") != "tune" and not series_path(series_dir, trial).exists()
        return args.fresh or series

    def tune_length(e: str) -> float:
        t = EXPERIMENTS[e].tune_s if args.tune_duration is None else args.tune_duration
        return min(t, durations[e]) if durations[e] else t

    def on_row(trial: Trial, row: dict) -> None:
        what = " ".join(str(v) for _, v in trial.labels)
        print(f"  done {trial.experiment} {what}: {row['status']}", flush=True)

    common = dict(progress=not args.no_progress, retry_errors=True, rerun=rerun, on_row=on_row)
    cases = [(e, k) for e in args.experiments for k in args.kinds]
    with Cluster(args.workers, args.scheduler) as cluster:
        # 1. tuning: every candidate of every kind on a short run.
        tuning: dict[tuple, list] = {case: [] for case in cases}
        if not args.no_tune:
            calls = [
                (e, k, name, candidate_overrides(e, factors))
                for e, k in cases
                for name, factors in CANDIDATES
            ]
            trials = [case_trial("tune", e, k, n, o, tune_length(e)) for e, k, n, o in calls]
            report = run_trials(trials, store, fn, cluster=cluster, desc="tune", **common)
            for (e, k, name, overrides), trial in zip(calls, trials, strict=True):
                m = measures(trial, report.row(trial))
                tuning[(e, k)].append(
                    {"candidate": name, "overrides": overrides, "score": score(e, m), "metrics": m}
                )
                print(f"tune {e:7s} {k:15s} {name:14s} score {_fmt(score(e, m))}", flush=True)

        def best(e: str, k: str) -> tuple[str, list[str]]:
            trials = tuning[(e, k)]
            if not trials:
                return "paper", []
            top = min(trials, key=lambda t: t["score"])
            return top["candidate"], top["overrides"]

        # 2. full runs with the chosen gains, and 3. the force steps.
        chosen = {case: best(*case) for case in cases}
        full = [case_trial("full", e, k, *chosen[(e, k)], durations[e]) for e, k in cases]
        shortest = min((d for d in durations.values() if d), default=None)
        step_s = min(STEP_S, shortest) if shortest else STEP_S
        step_list = [step_trial(k, step_s) for k in args.kinds]
        report = run_trials(full + step_list, store, fn, cluster=cluster, desc="run", **common)

    steps = {}
    for k, trial in zip(args.kinds, step_list, strict=True):
        m = measures(trial, report.row(trial))
        m.setdefault("step_at_s", math.nan)
        m.setdefault("peak_mm", math.nan)
        steps[k] = {**m, **load_series(series_dir, trial, _STEP_SERIES)}
    results: dict[str, dict] = {e: {} for e in args.experiments}
    for (e, k), trial in zip(cases, full, strict=True):
        m = measures(trial, report.row(trial))
        record = {
            "experiment": e,
            "kind": k,
            "scenario": EXPERIMENTS[e].scenario,
            "duration_s": durations[e],
            "candidate": chosen[(e, k)][0],
            "overrides": chosen[(e, k)][1],
            "score": score(e, m),
            "metrics": m,
            "tuning": tuning[(e, k)],
            "tune_duration_s": None if args.no_tune else tune_length(e),
            "force_step": {x: steps[k][x] for x in ("status", "step_at_s", "peak_mm")},
        }
        write_json(out / e / f"{k}.json", record)
        series = load_series(series_dir, trial, _CASE_SERIES)
        save_series(out / e / f"{k}_series.npz", series)
        results[e][k] = {**record, "series": series}
        print(
            f"run  {e:7s} {k:15s} {chosen[(e, k)][0]:14s} status {m['status']}, "
            f"score {_fmt(score(e, m))}",
            flush=True,
        )

    full_note = ", ".join(
        f"{e} {durations[e]:g} s" if durations[e] else f"{e} the whole task"
        for e in args.experiments
    )
    tune_note = "off (paper gains)"
    if not args.no_tune:
        tune_note = (
            "6 candidates per controller, "
            + ", ".join(f"{e} {tune_length(e):g} s" for e in args.experiments)
            + " per candidate, score = force mean / paper's + position mean / paper's"
        )
    notes = [
        f"Full runs: {full_note}; tuning: {tune_note}; force step: {step_s:g} s. "
        "Seed 0, the scenarios' sensor noise (0.15 N).",
        f"Wall time of this invocation: {time.perf_counter() - start:.0f} s (runs finished "
        f"by an earlier one come from OUT/{RESULTS_CSV}; each run's own wall time is in the "
        "table).",
    ]
    write_table(out, results, steps, notes)
    for experiment, by_kind in results.items():
        plot_errors(out, experiment, by_kind)
        plot_coupling(out, experiment, by_kind)
    if steps:
        plot_steps(out, steps)
    print(f"wrote {out / 'table.md'}")
    return 0


# The guard is required: worker processes (spawn) re-import this file.
if __name__ == "__main__":
    raise SystemExit(main())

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

Writes ``OUT/<experiment>/<kind>.json`` (gains chosen, tuning table, metrics, coupling
summary), ``OUT/<experiment>/<kind>_series.npz`` (error and coupling time series),
``OUT/table.md`` (every measure of every run) and figures: ``<experiment>_errors.png``
(force and position error over time per controller), ``<experiment>_coupling.png``
(eq. 32 vs eq. 34 on the null-space run's configurations and velocities, and each
controller's own force-to-position crosstalk |S_x J qdot_n| along its run) and
``force_step.png``. Finished simulations are cached in ``OUT/.cache`` (keyed by their
arguments), so an interrupted comparison resumes where it stopped; ``--fresh`` ignores it.

    python scripts/compare_controllers.py [--out results/compare] [--duration S|contact=S,...]
        [--experiments contact,knee] [--kinds null_space,admittance,...] [--no-tune]
        [--tune-duration S] [--jobs N] [--fresh]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import pickle
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

# The repository root on the path, so the script runs from a checkout without installing.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ns_drake.config.scenario import ScenarioError, load_scenario  # noqa: E402
from ns_drake.control import factory  # noqa: E402
from ns_drake.control.baselines import (  # noqa: E402
    closed_loop_coupling,
    split_coupling,
    task_jacobians,
)
from ns_drake.experiments import contact as contact_experiment  # noqa: E402
from ns_drake.experiments import knee as knee_experiment  # noqa: E402
from ns_drake.experiments.metrics import PAPER_TABLE1, PAPER_TABLE2  # noqa: E402
from ns_drake.sim import runner  # noqa: E402


@dataclass(frozen=True)
class Experiment:
    module: Any
    scenario: str
    position_axes: tuple
    force_directions: tuple
    position_key: str  # the metrics key of the position measure the score uses
    paper_force_mean_n: float
    paper_position_mean: float
    tune_s: float  # default length of a tuning run [s]


EXPERIMENTS = {
    "contact": Experiment(
        contact_experiment,
        "contact_logo",
        contact_experiment.CONTACT_POSITION_AXES,
        contact_experiment.CONTACT_FORCE_DIRECTIONS,
        "position_error_mean_mm",
        PAPER_TABLE1["force_error_mean_n"],
        PAPER_TABLE1["position_error_mean_mm"],
        8.0,
    ),
    "knee": Experiment(
        knee_experiment,
        "knee_flexion",
        knee_experiment.KNEE_POSITION_AXES,
        knee_experiment.KNEE_FORCE_DIRECTIONS,
        "rotation_error_mean_deg",
        PAPER_TABLE2["force_error_mean_n"],
        PAPER_TABLE2["rotation_error_mean_deg"],
        8.0,
    ),
}

# (name, {ControllerConfig field: factor}): the same candidates for every kind.
CANDIDATES = (
    ("paper", {}),
    ("T x0.5", {"T": 0.5}),
    ("T x2", {"T": 2.0}),
    ("c x0.5", {"c": 0.5}),
    ("c x2", {"c": 2.0}),
    ("task gains x2", {"position_gain": 2.0, "orientation_gain": 2.0}),
)
STEP_S, STEP_F0, STEP_F1 = 2.5, 10.0, 20.0
# Figures and series keep at most this many samples per run.
MAX_SERIES = 20000


# -------------------------------------------------------------------- running one case


def candidate_overrides(experiment: str, factors: dict[str, float]) -> list[str]:
    """``--set`` style overrides scaling the experiment's paper gains by ``factors``."""
    base = load_scenario(EXPERIMENTS[experiment].scenario).controller
    return [f"controller.{k}={getattr(base, k) * f!r}" for k, f in factors.items()]


def score(experiment: str, metrics: dict) -> float:
    """Both mean errors in units of the paper's; infinity for a stopped or empty run."""
    exp = EXPERIMENTS[experiment]
    f, p = metrics.get("force_error_mean_n"), metrics.get(exp.position_key)
    if metrics.get("status") != "ok" or f is None or p is None:
        return math.inf
    value = f / exp.paper_force_mean_n + p / exp.paper_position_mean
    return value if math.isfinite(value) else math.inf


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


def _decimate(n: int) -> np.ndarray:
    return np.arange(0, n, max(1, int(math.ceil(n / MAX_SERIES))))


def run_case(experiment: str, kind: str, overrides: list[str], duration: float | None) -> dict:
    """One simulation; returns its metrics and (decimated) error and coupling series."""
    exp = EXPERIMENTS[experiment]
    extra = [f"controller.kind={kind}", *overrides]
    if duration:
        extra.append(f"duration_s={duration!r}")
    scenario = load_scenario(exp.scenario, overrides=extra)
    metrics, log, handles = exp.module.run(scenario)
    t = log["state_t"]
    keep = _decimate(len(t))
    series: dict[str, np.ndarray] = {"t": t[keep]}
    if experiment == "contact":
        series["position_error"] = 1e3 * np.linalg.norm(
            log["pose_desired"][keep, :2] - log["tcp_K"][keep, :2], axis=1
        )  # mm
        series["force_error"] = np.abs(log["force_desired"][keep, 0] - log["force_measured"][keep])
    else:
        series["position_error"] = np.degrees(
            np.abs(log["pose_desired"][keep, 0] - log["flexion_rad"][keep])
        )  # deg
        series["force_error"] = np.linalg.norm(
            log["force_desired"][keep, :3] - log["force_measured"][keep], axis=1
        )
    # The coupling along the run, from the controller's own split of qdot (diagnostics).
    L = handles.controller.diagnostics_layout()
    diag, st = log["diagnostics"], log["state"]
    n = min(len(diag), len(st))
    dk = _decimate(n)
    station = handles.station
    J = task_jacobians(station.plant, station.rx90b, station.tcp_frame, handles.X_WK, st[dk, :6])
    qx, qn = diag[dk][:, L["qdot_x"]], diag[dk][:, L["qdot_n"]]
    own = closed_loop_coupling(J, exp.position_axes, qx, qn)
    rows = np.asarray(exp.position_axes)
    trans = rows >= 3
    # Contact: the in-plane rows in mm/s; knee: the rotation rows in deg/s.
    part = own["crosstalk_rows"][:, trans] * 1e3 if trans.any() else own["crosstalk_rows"]
    series["coupling_t"] = log["diagnostics_t"][dk]
    series["crosstalk"] = np.linalg.norm(part, axis=1) * (1.0 if trans.any() else 180 / np.pi)
    series["cartesian_cos"] = own["cartesian_cos"]
    if kind == "null_space" and scenario.controller.priority == "position":
        # Eq. 32 vs eq. 34/35 on the same configurations and velocities.
        split = split_coupling(J, exp.position_axes, exp.force_directions, qx, qn)
        series.update({k: v for k, v in split.items()})
    window = (series["coupling_t"] >= handles.task.t_task_start_s) & (
        series["coupling_t"] <= handles.task.t_task_end_s
    )
    if not window.any():  # a run shorter than the lead-in: the whole run
        window = np.ones_like(series["coupling_t"], dtype=bool)
    c = series["crosstalk"][window]
    metrics["crosstalk_rms"] = float(np.sqrt(np.mean(c**2))) if c.size else math.nan
    metrics["crosstalk_max"] = float(np.max(c)) if c.size else math.nan
    metrics["crosstalk_unit"] = "mm/s (in-plane rows)" if trans.any() else "deg/s (rotations)"
    for key in ("eq32", "eq34", "eq35"):
        if key in series:
            metrics[f"{key}_median_abs"] = float(np.median(np.abs(series[key][window])))
            metrics[f"{key}_max_abs"] = float(np.max(np.abs(series[key][window])))
    print(
        f"  done {experiment} {kind} {' '.join(overrides) or 'paper gains'}: "
        f"{metrics['status']}, {metrics['wall_time_s']:.0f} s wall",
        flush=True,
    )
    return {"metrics": metrics, "series": series}


def run_force_step(kind: str, duration: float) -> dict:
    """Flat probe, noise off, paper contact gains: position held, force 10 -> 20 N."""
    from pydrake.trajectories import PiecewisePolynomial

    from ns_drake.experiments.tasks import TaskTrajectories

    step_at = 0.4 * duration
    scenario = load_scenario(
        "flat_contact",
        # Noise off makes identical readings legitimate (a tool in free space reads
        # exactly 0), so the monitor's dropout check is switched off here.
        overrides=[
            "sensor.noise_std_n=0",
            "sensor.noise_std_nm=0",
            "safety.stuck_samples=1000000",
            f"controller.kind={kind}",
        ],
    )
    hold = PiecewisePolynomial(np.zeros((2, 1)))
    force = PiecewisePolynomial.ZeroOrderHold(
        [0.0, step_at, duration], np.array([[STEP_F0, STEP_F1, STEP_F1]])
    )
    task = TaskTrajectories("step", hold, force, duration, step_at, duration)
    cd = contact_experiment.build_contact_diagram(scenario, task=task)
    out = runner.simulate(
        cd.diagram,
        cd.diagram.CreateDefaultContext(),
        duration,
        progress=False,
        setup=lambda c: cd.station.set_initial_state(c, cd.q0),
        stop_check=lambda c: cd.monitor.run_finished(cd.monitor.GetMyContextFromRoot(c)),
    )
    log = cd.logs.arrays(cd.diagram, out.context)
    e = log["diagnostics"][:, cd.controller.diagnostics_layout()["task_error"]]
    t = log["diagnostics_t"]
    err = 1e3 * np.linalg.norm(e[:, 3:5], axis=1)
    after = (t > step_at) & (t <= step_at + 0.5)
    return {
        "status": out.status,
        "step_at_s": step_at,
        "t": log["state_t"],
        "force": -log["wrench_world"][:, 2],
        "error_t": t,
        "position_error_mm": err,
        "peak_mm": float(err[after].max()) if after.any() else math.nan,
    }


# -------------------------------------------------------------------- orchestration


# Bump when run_case / run_force_step change what they return: cached runs are then redone.
CACHE_VERSION = 1
_EMPTY_SERIES = ("t", "force_error", "position_error", "coupling_t", "crosstalk")


def _failure(name: str, err: BaseException) -> dict:
    status = f"error: {type(err).__name__}: {str(err).splitlines()[0][:200] if str(err) else ''}"
    if name == "step":
        empty = np.zeros(0)
        return {
            "status": status,
            "step_at_s": math.nan,
            "t": empty,
            "force": empty,
            "error_t": empty,
            "position_error_mm": empty,
            "peak_mm": math.nan,
        }
    return {"metrics": {"status": status}, "series": {k: np.zeros(0) for k in _EMPTY_SERIES}}


def cached_call(cache: Path | None, name: str, *args) -> dict:
    """``run_case`` ("case") or ``run_force_step`` ("step"), memoised in ``cache``.

    A comparison takes long; a re-run (after an interruption, or to add a kind) reuses
    every finished simulation whose arguments are unchanged. An exception inside one
    case is reported as that case's status instead of ending the comparison; it is not
    cached, so a re-run retries it.
    """
    fn = {"case": run_case, "step": run_force_step}[name]
    path = None
    if cache is not None:
        key = hashlib.sha1(repr((CACHE_VERSION, name, args)).encode()).hexdigest()[:16]
        path = cache / f"{name}-{key}.pkl"
        if path.exists():
            with path.open("rb") as f:
                return pickle.load(f)
    try:
        result = fn(*args)
    except Exception as err:  # One failed case must not end the others.
        print(f"  FAILED {name} {args}: {err!r}", flush=True)
        return _failure(name, err)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(result, f)
        os.replace(tmp, path)
    return result


def _pool_map(pool: ProcessPoolExecutor | None, cache: Path | None, name: str, calls) -> list:
    """cached_call(cache, name, *args) for each call, in order; in ``pool`` if given.

    One pool serves every phase: its workers import (and load the compiled control laws)
    once, instead of once per phase.
    """
    if pool is None or len(calls) <= 1:
        return [cached_call(cache, name, *args) for args in calls]
    futures = [pool.submit(cached_call, cache, name, *args) for args in calls]
    return [f.result() for f in futures]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1e4 else f"{value:.3e}"
    return str(value)


def write_table(out: Path, results: dict, steps: dict, notes: list[str]) -> None:
    lines = ["# Controller comparison", "", *notes, ""]
    for experiment, by_kind in results.items():
        exp = EXPERIMENTS[experiment]
        pos = "position_error" if experiment == "contact" else "rotation_error"
        unit = "mm" if experiment == "contact" else "deg"
        label = "pos. err" if experiment == "contact" else "rot. err"
        paper = PAPER_TABLE1 if experiment == "contact" else PAPER_TABLE2
        lines += [f"## {experiment} ({exp.scenario})", ""]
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
            row = [
                kind,
                r["candidate"],
                str(m.get("status")),
                _fmt(m.get(f"{pos}_max_{unit}")),
                _fmt(m.get(f"{pos}_mean_{unit}")),
                _fmt(m.get("force_error_max_n")),
                _fmt(m.get("force_error_mean_n")),
                _fmt(m.get("force_error_rms_n")),
                _fmt(m.get("force_measured_max_n")),
                _fmt(m.get("crosstalk_rms")),
                _fmt(m.get("crosstalk_max")),
                _fmt(r["score"]),
                f"{_fmt(m.get('sim_time_s'))} / {_fmt(m.get('wall_time_s'))}",
            ]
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
        lines.append("")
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
    (out / "table.md").write_text("\n".join(lines))


def plot(out: Path, results: dict, steps: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for experiment, by_kind in results.items():
        unit = "mm" if experiment == "contact" else "deg"
        fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        for kind, r in by_kind.items():
            s = r["series"]
            axes[0].plot(s["t"], s["force_error"], lw=0.8, label=kind)
            axes[1].plot(s["t"], s["position_error"], lw=0.8, label=kind)
        axes[0].set_ylabel("force error [N]")
        axes[1].set_ylabel(f"{'position' if unit == 'mm' else 'rotation'} error [{unit}]")
        axes[1].set_xlabel("t [s]")
        axes[1].set_yscale("symlog", linthresh=1e-3 if unit == "mm" else 1e-3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[0].set_title(f"{experiment}: errors over time")
        fig.tight_layout()
        fig.savefig(out / f"{experiment}_errors.png", dpi=110)
        plt.close(fig)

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
        axes[1].set_ylabel(
            "|S_x J qdot_n| " + ("in-plane [mm/s]" if unit == "mm" else "rotations [deg/s]")
        )
        axes[1].set_xlabel("t [s]")
        axes[1].set_title("each controller's force-loop velocity on its position rows")
        axes[1].legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        fig.savefig(out / f"{experiment}_coupling.png", dpi=110)
        plt.close(fig)

    if steps:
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
        fig.savefig(out / "force_step.png", dpi=110)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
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
    parser.add_argument("--jobs", type=int, default=1, help="parallel simulations")
    parser.add_argument(
        "--fresh", action="store_true", help="ignore finished runs cached in OUT/.cache"
    )
    args = parser.parse_args(argv)

    experiments = [e.strip() for e in args.experiments.split(",") if e.strip()]
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    for e in experiments:
        if e not in EXPERIMENTS:
            parser.error(f"--experiments: {e!r} is not one of {', '.join(EXPERIMENTS)}")
    for k in kinds:
        if k not in factory.KINDS:
            parser.error(f"--kinds: {k!r} is not one of {', '.join(factory.KINDS)}")
    try:
        durations = parse_durations(args.duration, experiments)
    except ValueError as err:
        parser.error(f"--duration: {err}")
    try:
        for e in experiments:
            for _, factors in CANDIDATES:
                load_scenario(EXPERIMENTS[e].scenario, overrides=candidate_overrides(e, factors))
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    cache = None if args.fresh else args.out / ".cache"
    start = time.perf_counter()

    def tune_length(e: str) -> float:
        t = EXPERIMENTS[e].tune_s if args.tune_duration is None else args.tune_duration
        return min(t, durations[e]) if durations[e] else t

    pool = (
        ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("spawn"))
        if args.jobs > 1
        else None
    )
    try:
        # 1. tuning: every candidate of every kind on a short run.
        cases = [(e, k) for e in experiments for k in kinds]
        tuning: dict[tuple, list] = {case: [] for case in cases}
        if not args.no_tune:
            calls = [
                (e, k, candidate_overrides(e, factors), tune_length(e), name)
                for e, k in cases
                for name, factors in CANDIDATES
            ]
            done = _pool_map(pool, cache, "case", [c[:4] for c in calls])
            for (e, k, overrides, _, name), r in zip(calls, done, strict=True):
                m = r["metrics"]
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
        full = _pool_map(
            pool, cache, "case", [(e, k, chosen[(e, k)][1], durations[e]) for e, k in cases]
        )
        shortest = min((d for d in durations.values() if d), default=None)
        step_s = min(STEP_S, shortest) if shortest else STEP_S
        step_list = _pool_map(pool, cache, "step", [(k, step_s) for k in kinds])
        steps = dict(zip(kinds, step_list, strict=True))
    finally:
        if pool is not None:
            pool.shutdown()

    results: dict[str, dict] = {e: {} for e in experiments}
    for (e, k), r in zip(cases, full, strict=True):
        m = r["metrics"]
        results[e][k] = {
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
            "series": r["series"],
        }
        folder = args.out / e
        folder.mkdir(parents=True, exist_ok=True)
        record = {key: v for key, v in results[e][k].items() if key != "series"}
        text = json.dumps(_jsonable(record), indent=2, sort_keys=True) + "\n"
        (folder / f"{k}.json").write_text(text)
        np.savez_compressed(folder / f"{k}_series.npz", **r["series"])
        print(
            f"run  {e:7s} {k:15s} {chosen[(e, k)][0]:14s} status {m['status']}, "
            f"score {_fmt(score(e, m))}",
            flush=True,
        )

    full_note = ", ".join(
        f"{e} {durations[e]:g} s" if durations[e] else f"{e} the whole task" for e in experiments
    )
    notes = [
        f"Full runs: {full_note}; tuning: "
        + ("off (paper gains)" if args.no_tune else "6 candidates per controller, ")
        + (
            ""
            if args.no_tune
            else ", ".join(f"{e} {tune_length(e):g} s" for e in experiments)
            + " per candidate, score = force mean / paper's + position mean / paper's"
        )
        + f"; force step: {step_s:g} s. Seed 0, the scenarios' sensor noise (0.15 N).",
        f"Wall time of this invocation: {time.perf_counter() - start:.0f} s (runs finished "
        "by an earlier one come from OUT/.cache; each run's own wall time is in the table).",
    ]
    write_table(args.out, results, steps, notes)
    plot(args.out, results, steps)
    print(f"wrote {args.out / 'table.md'}")
    return 0


# The guard is required: worker processes (spawn) re-import this file.
if __name__ == "__main__":
    raise SystemExit(main())

"""A trial function that keeps the whole run: its files in a folder, its scalars as the row.

``save_run(trial, out)`` runs the trial's experiment (``ns_drake.experiments.run``) and
writes ``OUT/<label values>/{metrics.json, log.npz, scenario.yaml}`` atomically with
``ns_drake.sim.write_results``, in the worker, so the big logs never travel back to the
scheduler; its row holds the scalar metrics (status, times, ...). A study that needs the
logs afterwards (figures, a combined log) reads the folders back with ``load_run``.
Resuming with the runner then skips a trial only while its folder is still there (see
``missing_run``).
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ns_drake import sim
from ns_drake.experiments import get_experiment, run
from ns_drake.sim import write_results
from ns_drake.studies.results import RESULTS_CSV
from ns_drake.studies.runner import Cluster, RunReport, run_trials
from ns_drake.studies.trials import Trial

SCALARS = (bool, int, float, str, type(None))


def _label_parts(trial: Trial) -> list[str]:
    """The trial's label values, or its id for a trial without labels."""
    return [str(v) for _, v in trial.labels] or [trial.trial_id]


def run_folder(out: str | Path, trial: Trial) -> Path:
    """``OUT/<label 1>/<label 2>/...`` (``OUT/<trial id>`` for a trial without labels)."""
    return Path(out).joinpath(*_label_parts(trial))


def scalar_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """The entries of a metrics dict that fit in one cell (lists and dicts stay in its
    metrics.json)."""
    return {k: v for k, v in metrics.items() if isinstance(v, SCALARS)}


def save_run(
    trial: Trial,
    out: str | Path,
    *,
    meshcat: Any = None,
    record: Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Runs the trial's experiment, writes its folder, returns its scalar metrics.

    The trial's labels are added to the metrics (a run's metrics.json then says which
    knee, which axis, ... it was). ``meshcat``, ``record`` and ``progress`` are for runs in
    this process (a live view); workers leave them unset.
    """
    scenario = trial.scenario()
    metrics, log, _ = run(
        get_experiment(trial.experiment),
        scenario,
        meshcat=meshcat,
        record=record,
        progress=progress,
    )
    metrics.update(trial.labels)
    write_results(run_folder(out, trial), metrics, log, scenario)
    return scalar_metrics(metrics)


def missing_run(out: str | Path, trial: Trial) -> bool:
    """Whether a finished trial's folder has lost its files (then it must run again)."""
    folder = run_folder(out, trial)
    return not ((folder / "metrics.json").exists() and (folder / "log.npz").exists())


def load_run(out: str | Path, trial: Trial) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(metrics, log) of a saved run, as ``save_run`` wrote them."""
    folder = run_folder(out, trial)
    metrics = json.loads((folder / "metrics.json").read_text())
    with np.load(folder / "log.npz") as data:
        log = {k: data[k] for k in data.files}
    return metrics, log


def watched_run(args: argparse.Namespace, trial: Trial) -> dict[str, Any]:
    """``save_run`` in this process with the script's live Meshcat (``--meshcat``) and/or
    a recording per run (``--record FILE.html`` becomes ``FILE_<label values>.html``);
    waits for the user before the next run."""
    meshcat = sim.make_meshcat(args)
    record = None
    if args.record is not None:
        tag = "_".join(_label_parts(trial))
        record = args.record.with_name(f"{args.record.stem}_{tag}{args.record.suffix}")
    metrics = save_run(
        trial, args.out, meshcat=meshcat, record=record, progress=not args.no_progress
    )
    sim.wait_for_user(meshcat, args)
    return metrics


def run_script_trials(
    args: argparse.Namespace,
    trials: list[Trial],
    *,
    desc: str,
    on_row: Callable[[Trial, dict], None],
) -> RunReport:
    """A diagram script's study (``add_study_arguments``): runs what is not finished in
    ``args.out`` yet, or everything with ``--fresh``, on the script's cluster, each run
    kept by ``save_run``. Watched (``--meshcat``/``--record``), every run goes again, one
    after the other in this process (``watched_run``). ``on_row`` sees each row as its
    run ends."""
    watched = args.meshcat or args.record is not None
    # Workers write the run folders themselves: an absolute path, whatever their cwd.
    fn = functools.partial(save_run, out=str(Path(args.out).resolve()))
    if watched:
        fn = functools.partial(watched_run, args)
    with Cluster(args.workers, args.scheduler, in_process=watched) as cluster:
        return run_trials(
            trials,
            Path(args.out) / RESULTS_CSV,
            fn,
            cluster=cluster,
            progress=not args.no_progress,
            retry_errors=True,
            rerun=lambda t, row: watched or args.fresh or missing_run(args.out, t),
            on_row=on_row,
            desc=desc,
        )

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

import json
from pathlib import Path
from typing import Any

import numpy as np

from ns_drake.experiments import get_experiment, run
from ns_drake.sim import write_results
from ns_drake.studies.trials import Trial

SCALARS = (bool, int, float, str, type(None))


def run_folder(out: str | Path, trial: Trial) -> Path:
    """``OUT/<label 1>/<label 2>/...`` (``OUT/<trial id>`` for a trial without labels)."""
    parts = [str(v) for _, v in trial.labels] or [trial.trial_id]
    return Path(out).joinpath(*parts)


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

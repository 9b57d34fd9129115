"""A trial: one simulation of a study as plain values, its identity, and running it safely.

Why it is built this way:
- A ``Trial`` is a frozen dataclass of strings and numbers (an experiment name, a named
  scenario, scenario overrides, a seed). The worker loads the scenario and builds its own
  Drake diagram, so nothing unpicklable (systems, contexts, plants) crosses the wire, and
  a worker of any cluster only needs ns_drake installed.
- A trial is identified by a hash of what determines its result (``trial_id``): the key
  that resuming matches on. Fields left at their defaults are not hashed, so the ids of
  the sweeps written before a field existed stay the same.
- A *trial function* ``fn(trial) -> dict`` runs on the worker; ``run_trial`` calls it and
  never raises: an exception becomes ``{"status": "error: Type: message"}``, one row of
  the results, and the study goes on. The default trial function runs the trial's
  experiment (``ns_drake.experiments.registry.run_experiment``) and returns its metrics.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ns_drake.config import Scenario, load_scenario
from ns_drake.experiments.registry import BASE_SCENARIOS
from ns_drake.studies.params import SURFACE_KEY, SweepError, override

DEFAULT_RUNNER = "ns_drake.experiments.registry:run_experiment"
# Columns that say which trial a row is, never offered as a measure.
ID_COLUMNS = ("trial_id", "experiment", "scenario", "scenario_file", "duration_s", "sets")

TrialFunction = Callable[["Trial"], dict[str, Any]]


@dataclass(frozen=True)
class Trial:
    """One simulation of a study: everything a worker needs, as plain picklable values.

    Attributes:
        experiment: an experiment of ``ns_drake.experiments.registry``.
        params: the study's coordinates, ``(dotted key, value)`` pairs (scenario overrides
            that are also columns of the results).
        seed: the scenario's seed for this trial (None: the scenario's own).
        duration_s: simulated seconds (None: the scenario's).
        sets: further ``key=value`` overrides, applied first.
        surface_offset_m: absolute ``environment.surface_offset_m`` (a jittered surface).
        runner: ``"module:function"`` called as ``function(experiment, scenario)`` by the
            default trial function (None: ``run_experiment``).
        scenario_name: the named scenario (None: the experiment's base scenario).
        scenario_file: a YAML file merged over it (``--scenario``); its content, not its
            path, is part of the identity. Workers must be able to read it.
        labels: ``(name, value)`` pairs that say what the trial is for (``knee``,
            ``phase``, ...): part of the identity and columns of the results.
    """

    experiment: str
    params: tuple[tuple[str, Any], ...] = ()
    seed: int | None = 0
    duration_s: float | None = None
    sets: tuple[str, ...] = ()
    surface_offset_m: float | None = None
    runner: str | None = None
    scenario_name: str | None = None
    scenario_file: str | None = None
    labels: tuple[tuple[str, Any], ...] = ()

    @property
    def base_scenario(self) -> str:
        """The named scenario the overrides apply to."""
        if self.scenario_name is not None:
            return self.scenario_name
        if self.experiment not in BASE_SCENARIOS:
            raise SweepError(f"experiment {self.experiment!r}: give its scenario_name")
        return BASE_SCENARIOS[self.experiment]

    def overrides(self) -> list[str]:
        """Scenario overrides in order: sets, duration, parameters, seed, surface offset."""
        out = list(self.sets)
        if self.duration_s is not None:
            out.append(f"duration_s={self.duration_s!r}")
        out += [override(k, v) for k, v in self.params]
        if self.seed is not None:
            out.append(f"seed={self.seed}")
        if self.surface_offset_m is not None:
            out.append(override(SURFACE_KEY, self.surface_offset_m))
        return out

    def scenario(self) -> Scenario:
        """The trial's scenario, loaded (and so checked) as a worker loads it."""
        return load_scenario(
            self.base_scenario, scenario_file=self.scenario_file, overrides=self.overrides()
        )

    def label(self, name: str, default: Any = None) -> Any:
        """The value of one of the trial's labels."""
        return dict(self.labels).get(name, default)

    @property
    def trial_id(self) -> str:
        """A hash of what determines the result: the key that resuming matches on."""
        ident: dict[str, Any] = {
            "experiment": self.experiment,
            "duration_s": self.duration_s,
            "sets": list(self.sets),
            "params": dict(sorted(self.params)),
            "seed": self.seed,
        }
        if self.surface_offset_m is not None:
            ident["surface_offset_m"] = self.surface_offset_m
        if self.runner is not None:
            ident["runner"] = self.runner
        if self.scenario_name is not None:
            ident["scenario"] = self.scenario_name
        if self.scenario_file is not None:
            text = Path(self.scenario_file).read_bytes()
            ident["scenario_file_sha256"] = hashlib.sha256(text).hexdigest()
        if self.labels:
            ident["labels"] = [list(pair) for pair in self.labels]
        text = json.dumps(ident, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def columns(self) -> dict[str, Any]:
        """The identity part of this trial's row: id, inputs, labels, params, seed."""
        row: dict[str, Any] = {"trial_id": self.trial_id, "experiment": self.experiment}
        if self.scenario_name is not None:
            row["scenario"] = self.scenario_name
        if self.scenario_file is not None:
            row["scenario_file"] = self.scenario_file
        row["duration_s"] = self.duration_s
        row["sets"] = json.dumps(list(self.sets)) if self.sets else ""
        row.update(self.labels)
        row.update(self.params)
        row["seed"] = self.seed
        if self.surface_offset_m is not None:
            row["surface_offset_m"] = self.surface_offset_m
        return row


# ---------------------------------------------------------------------------------------
# Running one trial (in a worker, or here).


def resolve_runner(path: str | None) -> Callable[[str, Scenario], dict[str, Any]]:
    """``"module:function"`` -> the function; None -> ``run_experiment``."""
    module_name, sep, attr = (path or DEFAULT_RUNNER).partition(":")
    if not sep or not module_name or not attr:
        raise SweepError(f"--runner {path!r}: expected MODULE:FUNCTION")
    try:
        fn = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as e:
        raise SweepError(f"--runner {path!r}: cannot be imported ({e})") from None
    if not callable(fn):
        raise SweepError(f"--runner {path!r}: is not callable")
    return fn


def experiment_metrics(trial: Trial) -> dict[str, Any]:
    """The default trial function: the trial's experiment on its scenario -> metrics."""
    return resolve_runner(trial.runner)(trial.experiment, trial.scenario())


def error_status(e: BaseException) -> str:
    """``error: Type: first line of the message``, at most 300 characters."""
    lines = str(e).strip().splitlines()
    text = f"{type(e).__name__}: {lines[0]}" if lines else type(e).__name__
    return f"error: {text}"[:300]


def is_error(status: Any) -> bool:
    """Whether a row's status says that its trial raised."""
    return isinstance(status, str) and status.startswith("error")


def run_trial(trial: Trial, fn: TrialFunction = experiment_metrics) -> dict[str, Any]:
    """``fn(trial)`` with ``status`` set (``"ok"`` unless it says otherwise); never raises.

    This is the Dask task. An exception (a scenario that fails to build, a runner bug)
    becomes ``{"status": "error: Type: message", "wall_time_s": ...}``.
    """
    start = time.perf_counter()
    try:
        metrics = fn(trial)
        if not isinstance(metrics, dict):
            raise TypeError(f"the trial function returned {type(metrics).__name__}, not a dict")
        metrics = dict(metrics)
        metrics.setdefault("status", "ok")
        return metrics
    except Exception as e:
        return {"wall_time_s": time.perf_counter() - start, "status": error_status(e)}


def trial_row(trial: Trial, metrics: dict[str, Any]) -> dict[str, Any]:
    """A results row: identity, parameters, seed, every measure, status last."""
    row = trial.columns()
    for key, value in metrics.items():
        if key != "status" and key not in row:
            row[key] = value
    row["status"] = metrics.get("status", "ok")
    return row


def measures(trial: Trial, row: dict[str, Any]) -> dict[str, Any]:
    """A row's measures again (what the trial function returned): identity columns and
    the empty cells of columns that other trials brought are left out."""
    ids = trial.columns()
    return {k: v for k, v in row.items() if k not in ids and v is not None}

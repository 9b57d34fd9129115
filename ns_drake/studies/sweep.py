"""Parameter studies on Dask distributed: grids or random samples over scenario keys.

What: a ``Study`` sweeps dotted scenario keys (``controller.T=0.1:0.3:5`` is
``linspace(0.1, 0.3, 5)``, ``controller.d=0.8,1.2,1.6`` a list) over a grid or over
``random`` uniform samples, runs every point for ``trials`` seeds (and optionally a small
random shift of the contact surface per trial), one Dask task per trial, and writes one row
per trial to ``OUT/results.csv`` plus a heat map (two keys) or line plot (one key) of the
mean of a chosen measure. ``main`` is the command line of ``scripts/sweep.py``.

Why it is built this way:
- A task carries a ``Trial``, a frozen dataclass of strings and numbers (the scenario
  overrides). The worker loads the scenario and builds its own Drake diagram, so nothing
  unpicklable (systems, contexts, plants) crosses the wire, and a worker of any cluster
  only needs ns_drake installed.
- Everything that can be checked is checked before a cluster starts: the ``--param``
  syntax and one scenario per point (unknown keys, ranges), so a typo costs a second and
  exits 2 with one line naming the key, not a study full of error rows.
- The same seeds are used at every point (common random numbers): differences between
  points then come from the parameters, not from different noise draws.
- A trial is identified by a hash of what determines its result (experiment, duration,
  sets, parameter values, seed, surface offset, runner). Rows are appended as trials
  finish, so an interrupted study resumes where it stopped and a re-run skips them.
- A trial that raises becomes a row with ``status = "error: ..."``; the study goes on.
- The embedded cluster uses processes with one thread each: the simulation is Python
  LeafSystem callbacks holding the GIL, so threads would not run in parallel.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
import dataclasses
import hashlib
import importlib
import io
import itertools
import json
import math
import os
import re
import sys
import tempfile
import time
import typing
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ns_drake.config.scenario import Scenario, ScenarioError, load_scenario
from ns_drake.experiments.registry import BASE_SCENARIOS

if TYPE_CHECKING:  # Dask is imported lazily: parsing, planning and --help do not need it.
    from distributed import Client

DEFAULT_RUNNER = "ns_drake.experiments.registry:run_experiment"
DEFAULT_MEASURE = "force_error_mean_n"
RESULTS_CSV = "results.csv"
SURFACE_KEY = "environment.surface_offset_m"
# The study sets the seed of every trial; a --param or --set on it would be overwritten.
PER_TRIAL_KEYS = ("seed",)
# Identity columns of a row: never offered as a --measure.
_ID_COLUMNS = ("trial_id", "experiment", "duration_s", "sets")
_INT = re.compile(r"^[-+]?\d+$")


class SweepError(ValueError):
    """A study is malformed (``--param`` syntax, counts, measure); one line naming it."""


# ---------------------------------------------------------------------------------------
# Values: the text of a spec item, an override and a CSV cell.


def _parse_scalar(text: str) -> Any:
    """A list item or CSV cell as bool, int, float or str (what the text looks like)."""
    if text == "":
        return None
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def _format(value: Any) -> str:
    """The inverse of ``_parse_scalar``; floats by repr so they read back bit for bit."""
    if isinstance(value, np.generic):
        value = value.item()  # numpy 2 reprs scalars as np.float64(...).
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int | str):
        return str(value)
    return json.dumps(value)


def _override(key: str, value: Any) -> str:
    """``key=value`` for load_scenario; a string is quoted so YAML keeps it a string."""
    if isinstance(value, str):
        return f"{key}={json.dumps(value)}"
    return f"{key}={_format(value)}"


def _schema_type(key: str) -> Any:
    """The Scenario field type at a dotted key, or None if there is no such leaf."""
    tp: Any = Scenario
    for part in key.split("."):
        if not dataclasses.is_dataclass(tp):
            return None
        hints = typing.get_type_hints(tp)
        if part not in hints:
            return None
        tp = hints[part]
    return tp


def _dedupe(items: typing.Iterable[Any]) -> list[Any]:
    out: list[Any] = []
    for item in items:
        if item not in out:
            out.append(item)
    return out


# ---------------------------------------------------------------------------------------
# The study: parameters, points, trials.


@dataclass(frozen=True)
class Param:
    """One swept scenario key: its grid values and, for a ``LO:HI:N`` range, its bounds.

    Random sampling draws uniformly within ``bounds`` for a range and uniformly among
    ``values`` for a list (a list may hold choices such as ``position,force``).
    """

    key: str
    values: tuple[Any, ...]
    bounds: tuple[float, float] | None = None
    integer: bool = False

    def sample(self, rng: np.random.Generator) -> Any:
        if self.bounds is None:
            return self.values[int(rng.integers(len(self.values)))]
        lo, hi = self.bounds
        if self.integer:
            return int(rng.integers(math.ceil(lo), math.floor(hi) + 1))
        return float(rng.uniform(lo, hi))


def parse_param(text: str) -> Param:
    """``KEY=LO:HI:N`` (linspace) or ``KEY=V1,V2,...`` (a list) as a Param.

    Only the syntax is checked here; ``plan`` checks keys and values against the schema.
    Raises:
        SweepError: one line naming the key.
    """
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise SweepError(f"--param {text!r}: expected KEY=LO:HI:N or KEY=V1,V2,...")
    if key in PER_TRIAL_KEYS:
        raise SweepError(f"{key}: is set per trial (--seed, --trials), not by --param")
    tp = _schema_type(key)
    integer = tp is int
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) != 3:
            raise SweepError(f"{key}: range {spec!r} must be LO:HI:N")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise SweepError(f"{key}: range {spec!r}: LO and HI must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SweepError(f"{key}: range {spec!r}: LO and HI must be finite")
        if not _INT.match(parts[2]) or int(parts[2]) < 1:
            raise SweepError(f"{key}: range {spec!r}: N must be a whole number >= 1")
        values: list[Any] = np.linspace(lo, hi, int(parts[2])).tolist()
        if integer:
            values = _dedupe(round(v) for v in values)
        return Param(key, tuple(values), (min(lo, hi), max(lo, hi)), integer)
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise SweepError(f"{key}: empty value in list {spec!r}")
    values = [_parse_scalar(s) for s in items]
    if tp is float:
        # 1 and 1.0 are the same gain: one trial identity and one CSV spelling.
        values = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in values]
    return Param(key, tuple(_dedupe(values)), None, integer)


def surface_jitter(seed: int, jitter_m: float) -> float:
    """The surface shift of the trial with this seed, uniform in [-jitter_m, jitter_m].

    Depends on the seed only, so the same trial index sees the same surface at every point
    (and the stream differs from the one Drake draws sensor noise from with this seed).
    """
    if jitter_m <= 0.0:
        return 0.0
    return float(np.random.default_rng([seed, 0x5EED]).uniform(-jitter_m, jitter_m))


@dataclass(frozen=True)
class Trial:
    """One simulation of a study: everything a worker needs, as plain picklable values."""

    experiment: str
    params: tuple[tuple[str, Any], ...]
    seed: int
    duration_s: float | None = None
    sets: tuple[str, ...] = ()
    surface_offset_m: float | None = None  # absolute offset, set when the surface jitters
    runner: str | None = None  # "module:function"; None runs ns_drake's experiment

    def overrides(self) -> list[str]:
        """Scenario overrides in order: sets, duration, parameters, seed, surface offset."""
        out = list(self.sets)
        if self.duration_s is not None:
            out.append(f"duration_s={self.duration_s!r}")
        out += [_override(k, v) for k, v in self.params]
        out.append(f"seed={self.seed}")
        if self.surface_offset_m is not None:
            out.append(_override(SURFACE_KEY, self.surface_offset_m))
        return out

    def scenario(self) -> Scenario:
        return load_scenario(BASE_SCENARIOS[self.experiment], overrides=self.overrides())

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
        text = json.dumps(ident, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def columns(self) -> dict[str, Any]:
        """The identity part of this trial's CSV row."""
        row: dict[str, Any] = {
            "trial_id": self.trial_id,
            "experiment": self.experiment,
            "duration_s": self.duration_s,
            "sets": json.dumps(list(self.sets)) if self.sets else "",
        }
        row.update(self.params)
        row["seed"] = self.seed
        if self.surface_offset_m is not None:
            row["surface_offset_m"] = self.surface_offset_m
        return row


@dataclass(frozen=True)
class Study:
    """A grid (or ``random`` samples) of scenario values, ``trials`` seeds per point.

    Trial seeds are ``seed, seed + 1, ...``; ``seed`` also seeds the random points.
    ``surface_jitter_m > 0`` shifts the contact surface of each trial by a seeded uniform
    draw in [-M, M] around the point's ``environment.surface_offset_m``.
    """

    experiment: str = "contact"
    params: tuple[Param, ...] = ()
    trials: int = 1
    random: int = 0
    seed: int = 0
    surface_jitter_m: float = 0.0
    duration_s: float | None = None
    sets: tuple[str, ...] = ()
    runner: str | None = None

    def __post_init__(self) -> None:
        if self.experiment not in BASE_SCENARIOS:
            known = ", ".join(BASE_SCENARIOS)
            raise SweepError(f"--experiment {self.experiment!r}: expected one of {known}")
        if self.trials < 1:
            raise SweepError(f"--trials {self.trials}: expected a whole number >= 1")
        if self.random < 0:
            raise SweepError(f"--random {self.random}: expected a whole number >= 0")
        if not 0 <= self.seed <= 2**31 - self.trials:
            raise SweepError(f"--seed {self.seed}: expected 0 <= seed <= 2**31 - trials")
        if not (math.isfinite(self.surface_jitter_m) and self.surface_jitter_m >= 0.0):
            raise SweepError(f"--surface-jitter {self.surface_jitter_m!r}: expected >= 0 m")
        if self.duration_s is not None and not self.duration_s > 0.0:
            raise SweepError(f"--duration {self.duration_s!r}: expected > 0 s")
        keys = [p.key for p in self.params]
        for key in keys:
            if keys.count(key) > 1:
                raise SweepError(f"{key}: given twice as --param")
        if self.duration_s is not None and "duration_s" in keys:
            raise SweepError("duration_s: given both by --duration and by --param")
        for assignment in self.sets:
            key = assignment.partition("=")[0].strip()
            if key in PER_TRIAL_KEYS:
                raise SweepError(f"{key}: is set per trial (--seed, --trials), not by --set")

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.params]

    def points(self) -> list[dict[str, Any]]:
        """The distinct parameter points in order (grid order, or the seeded samples)."""
        if self.random:
            rng = np.random.default_rng(self.seed)
            points = [{p.key: p.sample(rng) for p in self.params} for _ in range(self.random)]
        else:
            combos = itertools.product(*(p.values for p in self.params))
            points = [dict(zip(self.keys, combo, strict=True)) for combo in combos]
        return _dedupe(points)


def plan(study: Study) -> list[Trial]:
    """Every trial of the study, in order, after loading one scenario per point.

    Raises:
        ScenarioError: an unknown key or a bad value, one line naming the key.
        SweepError: a runner that cannot be imported.
    """
    if study.runner is not None:
        resolve_runner(study.runner)
    name = BASE_SCENARIOS[study.experiment]
    seeds = range(study.seed, study.seed + study.trials)
    checked_bases: set[float] = set()
    trials: list[Trial] = []
    seen: set[str] = set()
    for point in study.points():
        first = Trial(
            study.experiment,
            tuple(point.items()),
            seeds[0],
            study.duration_s,
            study.sets,
            None,
            study.runner,
        )
        scenario = load_scenario(name, overrides=first.overrides())
        offsets: list[float | None] = [None] * len(seeds)
        if study.surface_jitter_m > 0.0:
            base = scenario.environment.surface_offset_m
            if base not in checked_bases:  # Both extremes must be valid offsets.
                for extreme in (base - study.surface_jitter_m, base + study.surface_jitter_m):
                    try:
                        load_scenario(
                            name, overrides=[*first.overrides(), f"{SURFACE_KEY}={extreme!r}"]
                        )
                    except ScenarioError as e:
                        raise ScenarioError(
                            f"--surface-jitter {study.surface_jitter_m:g}: {e}"
                        ) from None
                checked_bases.add(base)
            offsets = [base + surface_jitter(s, study.surface_jitter_m) for s in seeds]
        for seed, offset in zip(seeds, offsets, strict=True):
            trial = dataclasses.replace(first, seed=seed, surface_offset_m=offset)
            if trial.trial_id not in seen:
                seen.add(trial.trial_id)
                trials.append(trial)
    return trials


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


def _error_status(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    text = f"{type(e).__name__}: {lines[0]}" if lines else type(e).__name__
    return f"error: {text}"[:300]


def run_trial(trial: Trial) -> dict[str, Any]:
    """Loads the trial's scenario, runs it and returns its metrics; never raises.

    This is the Dask task. An exception (a scenario that fails to build, a runner bug)
    becomes ``{"status": "error: Type: message", "wall_time_s": ...}``.
    """
    start = time.perf_counter()
    try:
        runner = resolve_runner(trial.runner)
        metrics = runner(trial.experiment, trial.scenario())
        if not isinstance(metrics, dict):
            raise TypeError(f"runner returned {type(metrics).__name__}, not a dict")
        metrics = dict(metrics)
        metrics.setdefault("status", "ok")
        return metrics
    except Exception as e:
        return {"wall_time_s": time.perf_counter() - start, "status": _error_status(e)}


def is_error(status: Any) -> bool:
    return isinstance(status, str) and status.startswith("error")


def trial_row(trial: Trial, metrics: dict[str, Any]) -> dict[str, Any]:
    """A CSV row: identity, parameters, seed, every measure, status last."""
    row = trial.columns()
    for key, value in metrics.items():
        if key != "status" and key not in row:
            row[key] = value
    row["status"] = metrics.get("status", "ok")
    return row


# ---------------------------------------------------------------------------------------
# The results file.


def _atomic_write_text(path: Path, text: str) -> None:
    """Replaces ``path`` in one step, so a crash never leaves a half-written table."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class ResultsTable:
    """``results.csv``: rows as text cells, appended as trials finish.

    Rows of other studies in the same file are kept. A row whose ``status`` is empty (a
    line cut off by a crash) does not count as finished. When a row brings a new column
    (a new measure, another study's parameter) the file is rewritten with the union.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.header: list[str] = []
        self.rows: list[dict[str, str]] = []
        if self.path.exists():
            with self.path.open(newline="") as f:
                reader = csv.DictReader(f)
                self.header = list(reader.fieldnames or [])
                self.rows = [
                    {k: v or "" for k, v in r.items() if k is not None}
                    for r in reader
                    if r.get("trial_id") and r.get("status")
                ]

    def finished(self) -> dict[str, dict[str, str]]:
        """trial_id -> its (last) row."""
        return {r["trial_id"]: r for r in self.rows}

    def add(self, row: dict[str, Any]) -> None:
        cells = {k: _format(v) for k, v in row.items()}
        new = [k for k in cells if k not in self.header]
        self.rows.append(cells)
        if new or not self.path.exists():
            at = self.header.index("status") if "status" in self.header else len(self.header)
            self.header[at:at] = [k for k in new if k != "status"]
            if "status" not in self.header:
                self.header.append("status")
            self._rewrite()
        else:
            with self.path.open("a", newline="") as f:
                csv.DictWriter(f, self.header, restval="", lineterminator="\n").writerow(cells)

    def drop(self, trial_ids: set[str]) -> None:
        before = len(self.rows)
        self.rows = [r for r in self.rows if r["trial_id"] not in trial_ids]
        if len(self.rows) != before:
            self._rewrite()

    def _rewrite(self) -> None:
        sink = io.StringIO()
        writer = csv.DictWriter(sink, self.header, restval="", lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows)
        _atomic_write_text(self.path, sink.getvalue())


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results.csv with cells parsed back (floats bit for bit)."""
    return [{k: _parse_scalar(v) for k, v in r.items()} for r in ResultsTable(Path(path)).rows]


# ---------------------------------------------------------------------------------------
# Running a study on Dask.


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux.
        return os.cpu_count() or 1


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client: of an existing scheduler, or of an embedded LocalCluster.

    The embedded cluster binds to 127.0.0.1 only, has no dashboard (no fixed port to
    clash on), and runs ``workers`` spawned processes with one thread each. Both are
    closed when the block ends, also on an exception.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout="10s") as client:
            yield client
        return
    # Spawn, never fork: this process runs threads (Dask's event loop, pydrake's), and a
    # fork of a threaded process may inherit locks held by threads that do not exist in
    # the child (Python 3.12 warns about it). Fork did work in a test here, with results
    # identical to serial runs, but nothing guarantees it. Spawn is Dask's default;
    # pinned so a user's Dask config cannot change it.
    with (
        dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}),
        LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # Without a dashboard the scheduler still serves health/metrics over HTTP, by
            # default on the fixed port 8787 (a clash with any other cluster): any free
            # loopback port instead.
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _warm_up(experiment: str) -> int:
    """Runs a 10 ms trial in a worker: imports Drake, compiles (or loads) the numba laws
    and parses the models, one-off costs per process that a benchmark should not time."""
    from ns_drake.experiments.registry import run_experiment

    scenario = load_scenario(BASE_SCENARIOS[experiment], overrides=["duration_s=0.01"])
    run_experiment(experiment, scenario)
    return os.getpid()


def warm_up(client: Client, experiment: str) -> None:
    """Warms every worker of the client's cluster (``client.run`` runs on each one)."""
    client.run(_warm_up, experiment)


def _execute(client: Client, todo: Sequence[Trial], table: ResultsTable, progress: bool) -> None:
    """Runs the trials on the cluster, adding each row as it finishes."""
    from distributed import as_completed
    from tqdm import tqdm

    # pure=False: a trial is always computed anew, never taken from a long-lived
    # cluster's memory of an earlier study.
    futures = client.map(run_trial, list(todo), pure=False)
    trial_of = {f.key: t for f, t in zip(futures, todo, strict=True)}
    errors = 0
    bar = tqdm(
        total=len(futures),
        unit="trial",
        desc="sweep",
        file=sys.stderr,
        disable=None if progress else True,  # None: only on a terminal.
    )
    try:
        for future in as_completed(futures):
            try:
                metrics = future.result()
            except (Exception, asyncio.CancelledError) as e:
                # The task never returned: its worker died (KilledWorker after the
                # scheduler's retries) or could not unpickle it (ns_drake missing there).
                metrics = {"status": _error_status(e)}
            future.release()
            row = trial_row(trial_of[future.key], metrics)
            table.add(row)
            if is_error(row["status"]):
                errors += 1
                bar.set_postfix(errors=errors)
            bar.update()
    except KeyboardInterrupt:
        client.cancel(futures)
        raise
    finally:
        bar.close()


@dataclass
class StudyResult:
    """What a study produced: its rows (plan order, parsed values) and what ran."""

    trials: list[Trial]
    rows: list[dict[str, Any]]
    executed: int
    skipped: int
    csv_path: Path
    figure: Path | None = None
    summary_path: Path | None = None

    @property
    def errors(self) -> int:
        return sum(is_error(r.get("status")) for r in self.rows)


def run_study(
    study: Study,
    out: str | Path,
    *,
    client: Client | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    retry_errors: bool = False,
    measure: str | None = None,
    echo: Callable[[str], None] | None = None,
) -> StudyResult:
    """Plans (validating before any cluster starts), skips finished trials, runs the rest.

    Uses ``client`` if given, else connects to ``scheduler``, else starts a LocalCluster
    of ``workers`` processes (closed at the end). With ``measure``, draws its mean per
    point to ``OUT/<measure>.png`` and writes ``OUT/summary_<measure>.csv``.

    Raises:
        ScenarioError, SweepError: bad input (before anything runs), or an unknown measure
            (after the results are written).
    """
    trials = plan(study)
    out = Path(out)
    table = ResultsTable(out / RESULTS_CSV)
    ids = {t.trial_id for t in trials}
    if retry_errors:
        table.drop({i for i, r in table.finished().items() if i in ids and is_error(r["status"])})
    done = table.finished()
    todo = [t for t in trials if t.trial_id not in done]
    if echo is not None:
        points = len({t.params for t in trials})
        where = scheduler or f"a local cluster of {workers or default_workers()} workers"
        if client is not None:
            where = "the given client"
        echo(
            f"sweep: {len(trials)} trials ({points} points), {len(trials) - len(todo)} "
            f"already in {table.path}, {len(todo)} to run" + (f" on {where}" if todo else "")
        )
    if todo:
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(open_client(workers, scheduler))
            _execute(client, todo, table, progress)
    finished = table.finished()
    # Every row with every column of the file, as read back from it.
    rows = [
        {k: _parse_scalar(finished[t.trial_id].get(k, "")) for k in table.header} for t in trials
    ]
    result = StudyResult(trials, rows, len(todo), len(trials) - len(todo), table.path)
    if measure is not None:
        stats = summarize(trials, rows, measure)
        result.summary_path = write_summary(stats, study.keys, measure, out)
        result.figure = plot_measure(study, stats, measure, out / f"{measure}.png")
    return result


# ---------------------------------------------------------------------------------------
# Summaries and figures.


@dataclass
class PointStats:
    """A measure over the trials of one point (only trials where it is finite count)."""

    point: dict[str, Any]
    trials: int
    n: int
    mean: float
    std: float
    min: float
    max: float


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def summarize(
    trials: Sequence[Trial], rows: Sequence[dict[str, Any]], measure: str
) -> list[PointStats]:
    """Mean, sample std, min and max of ``measure`` per point, in plan order."""
    if not any(measure in r for r in rows) and not all(is_error(r.get("status")) for r in rows):
        not_measures = {
            "seed",
            "surface_offset_m",
            *_ID_COLUMNS,
            *(k for t in trials for k, _ in t.params),
        }
        known = sorted({k for r in rows for k in r if _number(r.get(k)) is not None} - not_measures)
        raise SweepError(
            f"--measure {measure}: not a measure of this study; results are in "
            f"{RESULTS_CSV}; known: {', '.join(known)}"
        )
    groups: dict[tuple, list[float | None]] = {}
    for trial, row in zip(trials, rows, strict=True):
        groups.setdefault(trial.params, []).append(_number(row.get(measure)))
    stats = []
    for params, values in groups.items():
        v = np.array([x for x in values if x is not None])
        nan = float("nan")
        stats.append(
            PointStats(
                dict(params),
                len(values),
                len(v),
                float(v.mean()) if len(v) else nan,
                float(v.std(ddof=1)) if len(v) > 1 else (0.0 if len(v) else nan),
                float(v.min()) if len(v) else nan,
                float(v.max()) if len(v) else nan,
            )
        )
    return stats


def write_summary(
    stats: Sequence[PointStats], keys: Sequence[str], measure: str, out: Path
) -> Path:
    path = out / f"summary_{measure}.csv"
    sink = io.StringIO()
    writer = csv.writer(sink, lineterminator="\n")
    writer.writerow([*keys, "trials", "n", "mean", "std", "min", "max"])
    for s in stats:
        writer.writerow(
            [_format(s.point[k]) for k in keys]
            + [s.trials, s.n]
            + [_format(x) for x in (s.mean, s.std, s.min, s.max)]
        )
    _atomic_write_text(path, sink.getvalue())
    return path


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _axis(values: Sequence[Any]) -> tuple[list[float], list[str] | None]:
    """Numeric values as positions; anything else as categories 0, 1, ... with labels."""
    if all(_number(v) is not None for v in values):
        return [float(v) for v in values], None
    cats = _dedupe(values)
    return [float(cats.index(v)) for v in values], [_label(c) for c in cats]


def _colorbar(fig: Any, mappable: Any, ax: Any, measure: str) -> None:
    bar = fig.colorbar(mappable, ax=ax, label=f"{measure} (mean)")
    bar.formatter.set_useOffset(False)  # An offset label would sit on top of the title.
    bar.update_ticks()


def plot_measure(
    study: Study, stats: Sequence[PointStats], measure: str, path: Path
) -> Path | None:
    """Line plot (one key) or heat map (two keys, grid; scatter for random samples).

    Shows the mean over trials with min/max (band) and std (bars or cell text). Returns
    None (no figure) for zero or more than two keys or when no trial has the measure.
    """
    keys = study.keys
    ok = [s for s in stats if s.n]
    if not ok or not 1 <= len(keys) <= 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    title = f"{study.experiment}: {measure}\nmean over {study.trials} trial(s) per point"
    if len(keys) == 1:
        if all(_number(s.point[keys[0]]) is not None for s in ok):
            ok.sort(key=lambda s: s.point[keys[0]])  # Random samples come unordered.
        x, labels = _axis([s.point[keys[0]] for s in ok])
        mean = np.array([s.mean for s in ok])
        ax.fill_between(x, [s.min for s in ok], [s.max for s in ok], alpha=0.25, label="min-max")
        ax.errorbar(x, mean, yerr=[s.std for s in ok], marker="o", capsize=4, label="mean ± std")
        if labels is not None:
            ax.set_xticks(range(len(labels)), labels)
        ax.set_xlabel(keys[0])
        ax.set_ylabel(measure)
        ax.grid(True, alpha=0.3)
        ax.legend()
    elif study.random:
        x, xl = _axis([s.point[keys[0]] for s in ok])
        y, yl = _axis([s.point[keys[1]] for s in ok])
        sc = ax.scatter(x, y, c=[s.mean for s in ok], s=80, cmap="viridis", edgecolors="k")
        _colorbar(fig, sc, ax, measure)
        if xl is not None:
            ax.set_xticks(range(len(xl)), xl)
        if yl is not None:
            ax.set_yticks(range(len(yl)), yl)
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
    else:
        xs, ys = study.params[0].values, study.params[1].values
        grid = np.full((len(ys), len(xs)), np.nan)
        for s in ok:
            grid[ys.index(s.point[keys[1]]), xs.index(s.point[keys[0]])] = s.mean
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        _colorbar(fig, im, ax, measure)
        lo, hi = np.nanmin(grid), np.nanmax(grid)
        for s in ok:
            i, j = xs.index(s.point[keys[0]]), ys.index(s.point[keys[1]])
            dark = hi > lo and (s.mean - lo) / (hi - lo) < 0.5
            ax.text(
                i,
                j,
                f"{s.mean:.4g}\n±{s.std:.2g}",
                ha="center",
                va="center",
                fontsize=8,
                color="white" if dark else "black",
            )
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
        ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
        title += " (cell: mean ± std)"
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------
# The speed-up of more workers.

BENCHMARK_PARAM = "controller.d=0.8,1.2,1.6,2.0"
BENCHMARK_TRIALS = 2
BENCHMARK_DURATION_S = 1.0


def benchmark_speedup(study: Study, worker_counts: Sequence[int] = (1, 2)) -> dict[str, Any]:
    """Runs the same study on LocalClusters of each size; wall times and speed-up.

    ``workers_N_s`` times the study alone (submit to last row) on a cluster whose workers
    have run one 10 ms trial (imports, numba, model parsing); ``startup_N_s`` is the
    cluster start plus that warm-up, paid once per study whatever its length. Each run
    writes to a fresh temporary folder, so nothing is skipped. ``identical_results``
    compares every cell of the runs' tables but wall_time_s.
    """
    trials = plan(study)
    # Another process busy on a core halves what 2 workers can gain: say how busy it was.
    out: dict[str, Any] = {"loadavg_1m_before": round(os.getloadavg()[0], 2)}
    tables = []
    errors = 0
    for n in worker_counts:
        with tempfile.TemporaryDirectory(prefix="ns_drake-sweep-bench-") as tmp:
            t0 = time.perf_counter()
            with open_client(workers=n) as client:
                warm_up(client, study.experiment)
                cpu0 = client.run(time.process_time)
                t1 = time.perf_counter()
                result = run_study(study, tmp, client=client, progress=False)
                t2 = time.perf_counter()
                cpu1 = client.run(time.process_time)
            out[f"workers_{n}_s"] = round(t2 - t1, 3)
            out[f"startup_{n}_s"] = round(t1 - t0, 3)
            # CPU the workers got / (wall x workers): well below 1 means that other
            # processes took cores from them, and the speed-up says little.
            cpu = sum(cpu1[w] - cpu0[w] for w in cpu1)
            out[f"cpu_share_{n}"] = round(cpu / ((t2 - t1) * n), 3)
            errors = max(errors, result.errors)
            rows = ResultsTable(result.csv_path).finished()
            tables.append(
                {i: {k: v for k, v in r.items() if k != "wall_time_s"} for i, r in rows.items()}
            )
    first, last = worker_counts[0], worker_counts[-1]
    out["speedup"] = round(out[f"workers_{first}_s"] / out[f"workers_{last}_s"], 3)
    out.update(
        trials=len(trials),
        trial_duration_s=study.duration_s,
        cores=default_workers(),
        errors=errors,
        identical_results=all(t == tables[0] for t in tables),
    )
    return out


# ---------------------------------------------------------------------------------------
# Command line (scripts/sweep.py).


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sweep.py",
        description="Parameter study over scenario keys on Dask distributed.",
    )
    p.add_argument("--experiment", choices=sorted(BASE_SCENARIOS), default="contact")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help="swept key: KEY=LO:HI:N (linspace) or KEY=V1,V2,... (repeatable)",
    )
    p.add_argument(
        "--random", type=int, default=0, metavar="N", help="N random points, not the grid"
    )
    p.add_argument("--trials", type=int, default=None, metavar="N", help="seeds per point (1)")
    p.add_argument("--seed", type=int, default=0, help="first trial seed; seeds --random too")
    p.add_argument(
        "--surface-jitter",
        type=float,
        default=0.0,
        metavar="M",
        help="shift the surface per trial, uniform in [-M, M] m (environment.surface_offset_m)",
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="simulated seconds")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario override for every trial (repeatable)",
    )
    p.add_argument("--workers", type=int, default=None, help="local worker processes (all cores)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="existing cluster")
    p.add_argument("--out", type=Path, default=Path("results") / "sweep", help="output dir")
    p.add_argument("--measure", default=DEFAULT_MEASURE, help="measure to plot (mean per point)")
    p.add_argument("--retry-errors", action="store_true", help="re-run trials that ended in error")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--runner",
        default=None,
        metavar="MODULE:FUNC",
        help="call FUNC(experiment, scenario) -> metrics instead of ns_drake's experiment",
    )
    p.add_argument(
        "--benchmark-speedup",
        action="store_true",
        help="run the study with 1 and 2 workers and print the speed-up as JSON "
        f"(default study: --param {BENCHMARK_PARAM} --trials {BENCHMARK_TRIALS} "
        f"--duration {BENCHMARK_DURATION_S:g})",
    )
    return p


def study_from_args(args: argparse.Namespace) -> Study:
    """The Study of the command line (the benchmark's defaults when it is asked for)."""
    params = list(args.param)
    trials, duration = args.trials, args.duration
    if args.benchmark_speedup and not params:
        params = [BENCHMARK_PARAM]
        trials = trials or BENCHMARK_TRIALS
        duration = duration if duration is not None else BENCHMARK_DURATION_S
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers {args.workers}: expected a whole number >= 1")
    return Study(
        experiment=args.experiment,
        params=tuple(parse_param(p) for p in params),
        trials=trials or 1,
        random=args.random,
        seed=args.seed,
        surface_jitter_m=args.surface_jitter,
        duration_s=duration,
        sets=tuple(args.set),
        runner=args.runner,
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        study = study_from_args(args)
        if args.benchmark_speedup:
            print(json.dumps(benchmark_speedup(study)))
            return 0
        result = run_study(
            study,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.no_progress,
            retry_errors=args.retry_errors,
            measure=args.measure,
            echo=lambda line: print(line, flush=True),
        )
    except (SweepError, ScenarioError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. no scheduler listening at --scheduler.
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; finished trials are saved, re-run to resume", file=sys.stderr)
        return 130
    print(
        f"{result.executed} run, {result.skipped} skipped, {result.errors} with errors; "
        f"wrote {result.csv_path}"
        + (f", {result.figure}" if result.figure else "")
        + (f", {result.summary_path}" if result.summary_path else "")
    )
    if result.figure is None:
        why = f"no trial has a finite {args.measure}"
        if not 1 <= len(study.keys) <= 2:
            why = f"{len(study.keys)} swept keys (a line needs 1, a heat map 2)"
        print(f"no figure: {why}")
    return 0

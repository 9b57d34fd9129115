"""Parameter studies: grids or random samples over scenario keys, seeds per point.

What: a ``Study`` sweeps dotted scenario keys (``controller.T=0.1:0.3:5`` is
``linspace(0.1, 0.3, 5)``, ``controller.d=0.8,1.2,1.6`` a list) over a grid or over
``random`` uniform samples, runs every point for ``trials`` seeds (and optionally a small
random shift of the contact surface per trial) through the study runner
(``ns_drake.studies.runner``), and writes one row per trial to ``OUT/results.csv`` plus
the summary and a heat map (two keys) or line plot (one key) of the mean of a measure.

Why it is built this way:
- Everything that can be checked is checked before a cluster starts: the ``--param``
  syntax and one scenario per point (unknown keys, ranges), so a typo costs a second and
  exits 2 with one line naming the key, not a study full of error rows.
- The same seeds are used at every point (common random numbers): differences between
  points then come from the parameters, not from different noise draws.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ns_drake.config import ScenarioError, load_scenario
from ns_drake.experiments.registry import BASE_SCENARIOS
from ns_drake.studies.params import (
    PER_TRIAL_KEYS,
    SURFACE_KEY,
    Param,
    SweepError,
    grid_points,
    random_points,
    surface_jitter,
)
from ns_drake.studies.plots import plot_measure
from ns_drake.studies.results import RESULTS_CSV, summarize, write_summary
from ns_drake.studies.runner import RunReport, run_trials
from ns_drake.studies.trials import Trial, is_error, resolve_runner

if TYPE_CHECKING:
    from distributed import Client

DEFAULT_MEASURE = "force_error_mean_n"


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
            return random_points(self.params, self.random, self.seed)
        return grid_points(self.params)


def _check_jitter(study: Study, first: Trial, base: float) -> None:
    """Both extremes of the jittered surface must be valid offsets."""
    for extreme in (base - study.surface_jitter_m, base + study.surface_jitter_m):
        try:
            load_scenario(
                first.base_scenario, overrides=[*first.overrides(), f"{SURFACE_KEY}={extreme!r}"]
            )
        except ScenarioError as e:
            raise ScenarioError(f"--surface-jitter {study.surface_jitter_m:g}: {e}") from None


def plan(study: Study) -> list[Trial]:
    """Every trial of the study, in order, after loading one scenario per point.

    Raises:
        ScenarioError: an unknown key or a bad value, one line naming the key.
        SweepError: a runner that cannot be imported.
    """
    if study.runner is not None:
        resolve_runner(study.runner)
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
        scenario = first.scenario()
        offsets: list[float | None] = [None] * len(seeds)
        if study.surface_jitter_m > 0.0:
            base = scenario.environment.surface_offset_m
            if base not in checked_bases:
                _check_jitter(study, first, base)
                checked_bases.add(base)
            offsets = [base + surface_jitter(s, study.surface_jitter_m) for s in seeds]
        for seed, offset in zip(seeds, offsets, strict=True):
            trial = dataclasses.replace(first, seed=seed, surface_offset_m=offset)
            if trial.trial_id not in seen:
                seen.add(trial.trial_id)
                trials.append(trial)
    return trials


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


def figure_title(study: Study, measure: str) -> str:
    return f"{study.experiment}: {measure}\nmean over {study.trials} trial(s) per point"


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
    report: RunReport = run_trials(
        trials,
        out / RESULTS_CSV,
        client=client,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        retry_errors=retry_errors,
        echo=echo,
        desc="sweep",
        detail=f" ({len({t.params for t in trials})} points)",
    )
    result = StudyResult(trials, report.rows, report.executed, report.skipped, report.path)
    if measure is not None:
        summary = summarize(trials, report.rows, measure)
        result.summary_path = write_summary(summary, measure, out)
        values = None
        if len(study.params) == 2 and not study.random:
            values = (study.params[0].values, study.params[1].values)
        result.figure = plot_measure(
            summary,
            study.keys,
            measure,
            out / f"{measure}.png",
            title=figure_title(study, measure),
            grid_values=values,
        )
    return result

"""The command line of scripts/sweep.py: a parameter study, or the workers' speed-up.

A bad ``--param``, ``--set`` or key exits 2 with one line naming it, before a cluster
starts; no scheduler at ``--scheduler`` exits 1; Ctrl-C exits 130 with the finished trials
saved (a re-run resumes).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ns_drake.config import ScenarioError
from ns_drake.experiments.registry import BASE_SCENARIOS
from ns_drake.sim import exit_with_error
from ns_drake.studies.benchmark import (
    BENCHMARK_DURATION_S,
    BENCHMARK_PARAM,
    BENCHMARK_TRIALS,
    benchmark_speedup,
)
from ns_drake.studies.params import SweepError, parse_param
from ns_drake.studies.sweep import DEFAULT_MEASURE, Study, run_study


def add_cluster_arguments(parser: argparse.ArgumentParser, default_workers: int | None) -> None:
    """``--workers N`` (embedded LocalCluster; ``--jobs`` is an alias) and ``--scheduler``:
    where every script that runs many simulations runs them."""
    parser.add_argument(
        "--workers",
        "--jobs",
        dest="workers",
        type=int,
        default=default_workers,
        help="local worker processes" + (" (all cores)" if default_workers is None else ""),
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="existing cluster"
    )


def check_workers(workers: int | None) -> None:
    if workers is not None and workers < 1:
        raise SweepError(f"--workers {workers}: expected a whole number >= 1")


def add_study_arguments(parser: argparse.ArgumentParser, default_workers: int | None) -> None:
    """``add_cluster_arguments`` and ``--fresh``: a diagram script whose runs are a
    resumable study (``DIR/results.csv``; ``--fresh`` runs finished runs again)."""
    add_cluster_arguments(parser, default_workers)
    parser.add_argument("--fresh", action="store_true", help="run finished runs again")


def check_study_arguments(args: argparse.Namespace) -> str | None:
    """Exits 2 with one line for a bad ``--workers``; returns ``--scenario`` as an absolute
    path (a worker may run in another directory), or None."""
    try:
        check_workers(args.workers)
    except SweepError as e:
        exit_with_error(str(e))
    return None if args.scenario is None else str(Path(args.scenario).resolve())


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
    add_cluster_arguments(p, None)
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
    check_workers(args.workers)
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

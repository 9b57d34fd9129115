"""What a diagram script does with an experiment, written once: the scenario from the
command line (a bad value exits 2 before anything is built), the run with the Meshcat
options (``--meshcat`` live with sliders, ``--record`` a replay), the result files."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from pydrake.geometry import Meshcat

from ns_drake import sim
from ns_drake.experiments.build import run
from ns_drake.experiments.spec import ExperimentRun, ExperimentSpec


def run_from_command_line(
    spec: ExperimentSpec,
    args: argparse.Namespace,
    extra: Sequence[str] = (),
    *,
    out: Path | None = None,
    record: Path | None = None,
) -> tuple[ExperimentRun, Meshcat | None]:
    """Runs ``spec`` on the scenario the command line describes and writes OUT/metrics.json,
    log.npz and scenario.yaml.

    Args:
        spec: the experiment; its ``scenario`` is the named scenario the flags modify.
        args: parsed with ``sim.add_common_arguments``.
        extra: the script's own overrides (e.g. ``--speed``), applied before ``--set``.
        out: the output folder (default ``args.out``).
        record: the replay file (default ``args.record``).

    Returns:
        The run and the Meshcat instance (for ``sim.wait_for_user``), if any.
    """
    scenario = sim.scenario_from_args(args, spec.scenario, extra)
    meshcat = sim.make_meshcat(args)
    with sim.bad_input_exits():  # e.g. a task beyond the safety limits: exit 2, unsimulated
        result = run(
            spec,
            scenario,
            meshcat=meshcat,
            record=args.record if record is None else record,
            progress=not args.no_progress,
            sliders=args.meshcat,
        )
    sim.write_results(args.out if out is None else out, result.metrics, result.log, scenario)
    return result, meshcat

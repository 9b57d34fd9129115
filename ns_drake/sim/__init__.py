"""The one simulation loop, its logs and result files, and the scripts' command line.

* ``simulate`` (``simulate.py``): any Diagram from a fresh, seeded context, with a
  stop condition, a Meshcat recording and a status instead of exceptions;
* ``Logs`` (``logs.py``): named VectorLogSinks read back as arrays;
* ``write_results`` and ``atomic_write`` (``results.py``): metrics.json, log.npz,
  scenario.yaml, each written through a temporary file;
* ``add_common_arguments``, ``scenario_from_args``, ``make_meshcat``, ``wait_for_user``
  (``cli.py``): the command-line contract of every diagram script.
"""

from ns_drake.sim.cli import (
    add_common_arguments,
    bad_input_exits,
    exit_with_error,
    make_meshcat,
    overrides_from_args,
    scenario_from_args,
    wait_for_user,
)
from ns_drake.sim.logs import LOG_PERIOD_S, Logs
from ns_drake.sim.results import atomic_write, jsonable, write_json, write_results
from ns_drake.sim.simulate import RunOutcome, simulate

__all__ = [
    "LOG_PERIOD_S",
    "Logs",
    "RunOutcome",
    "add_common_arguments",
    "atomic_write",
    "bad_input_exits",
    "exit_with_error",
    "jsonable",
    "make_meshcat",
    "overrides_from_args",
    "scenario_from_args",
    "simulate",
    "wait_for_user",
    "write_json",
    "write_results",
]

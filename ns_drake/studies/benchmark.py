"""The speed-up of more workers: the same study on LocalClusters of 1 and 2 processes.

``scripts/sweep.py --benchmark-speedup`` prints ``benchmark_speedup``'s JSON. The study
alone is timed (submit to last row), on workers that have already run one 10 ms trial, so
imports, numba and model parsing (paid once per worker) do not count; the cluster start
and that warm-up are reported beside it. A loaded machine is reported too (the load
average before, and the CPU share the workers got), since another busy process halves what
two workers can gain.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ns_drake.config import load_scenario
from ns_drake.experiments.registry import BASE_SCENARIOS
from ns_drake.studies.results import ResultsStore
from ns_drake.studies.runner import default_workers, open_client
from ns_drake.studies.sweep import Study, plan, run_study

if TYPE_CHECKING:
    from distributed import Client

BENCHMARK_PARAM = "controller.d=0.8,1.2,1.6,2.0"
BENCHMARK_TRIALS = 2
BENCHMARK_DURATION_S = 1.0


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
            # The cells as text: NaN equals NaN there, as it should for "identical".
            cells = ResultsStore(result.csv_path).frame.to_dict("records")
            tables.append(
                {r["trial_id"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in cells}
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

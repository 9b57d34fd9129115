"""THE study runner: many trials on Dask (or here), resumed by trial id, errors as rows.

``run_trials(trials, store, fn)`` runs ``fn(trial)`` for every trial that ``store`` has no
row for, on an embedded LocalCluster by default, on an existing scheduler with
``scheduler="tcp://HOST:PORT"``, on a given ``client``, or in this process
(``in_process=True``: a live Meshcat, a debugger). Each result becomes a row of the store
as it arrives, so an interrupted study resumes where it stopped. Every script that runs
many simulations (scripts/sweep.py, scripts/compare_controllers.py,
diagrams/knee_laxity.py) goes through here.

Why it is built this way:
- The embedded cluster uses processes with one thread each: the simulation is Python
  LeafSystem callbacks holding the GIL, so threads would not run in parallel.
- Workers are spawned, never forked (see ``open_client``), bind to loopback only and have
  no dashboard, so a study opens no port to the network and clashes with no other.
- Nothing starts when nothing is left to run: a finished study re-run connects to no
  cluster at all.
- A trial whose task never returns (its worker died, or could not unpickle it) is an
  error row like a trial that raised; Ctrl-C cancels what is queued and keeps the rows.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ns_drake.studies.results import ResultsStore
from ns_drake.studies.trials import (
    Trial,
    TrialFunction,
    error_status,
    experiment_metrics,
    is_error,
    run_trial,
    trial_row,
)

if TYPE_CHECKING:  # Dask is imported lazily: parsing, planning and --help do not need it.
    from distributed import Client

Rerun = Callable[[Trial, dict[str, Any]], bool]


def default_workers() -> int:
    """The cores this process may use."""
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


class Cluster:
    """Where trials run: opened on first use, kept for later ``run_trials`` calls, closed
    by ``close`` (or the ``with`` block). A finished study never opens it.

    Args:
        workers: processes of the embedded LocalCluster (None: all cores).
        scheduler: ``tcp://HOST:PORT`` of an existing cluster instead.
        client: an open Dask client to use instead (left open).
        in_process: run the trials here, one after the other (a live Meshcat, a debugger).
    """

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        *,
        client: Client | None = None,
        in_process: bool = False,
    ) -> None:
        self.workers, self.scheduler, self.in_process = workers, scheduler, in_process
        self._client = client
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stack.close()

    def describe(self) -> str:
        if self.in_process:
            return "this process"
        if self._client is not None:
            return "the given client"
        return self.scheduler or f"a local cluster of {self.workers or default_workers()} workers"

    def client(self) -> Client:
        if self._client is None:
            self._client = self._stack.enter_context(open_client(self.workers, self.scheduler))
        return self._client

    def map(self, fn: TrialFunction, todo: Sequence[Trial]) -> Iterator[tuple[Trial, dict]]:
        """(trial, metrics) as each trial finishes; an error is a metrics dict too."""
        if self.in_process:
            for trial in todo:
                yield trial, run_trial(trial, fn)
            return
        from distributed import as_completed

        client = self.client()
        # pure=False: a trial is always computed anew, never taken from a long-lived
        # cluster's memory of an earlier study.
        futures = client.map(run_trial, list(todo), fn=fn, pure=False)
        trial_of = {f.key: t for f, t in zip(futures, todo, strict=True)}
        try:
            for future in as_completed(futures):
                try:
                    metrics = future.result()
                except (Exception, asyncio.CancelledError) as e:
                    # The task never returned: its worker died (KilledWorker after the
                    # scheduler's retries) or could not unpickle it (ns_drake missing).
                    metrics = {"status": error_status(e)}
                future.release()
                yield trial_of[future.key], metrics
        except (KeyboardInterrupt, GeneratorExit):
            client.cancel(futures)
            raise


@dataclass
class RunReport:
    """What ``run_trials`` did: the rows of the trials (in their order, parsed back from
    the store), how many ran now and how many were already there."""

    trials: list[Trial]
    rows: list[dict[str, Any]]
    executed: int
    skipped: int
    path: Path

    @property
    def errors(self) -> int:
        return sum(is_error(r.get("status")) for r in self.rows)

    def row(self, trial: Trial) -> dict[str, Any]:
        return self.rows[self.trials.index(trial)]


def pending(
    trials: Sequence[Trial],
    store: ResultsStore,
    retry_errors: bool = False,
    rerun: Rerun | None = None,
) -> list[Trial]:
    """The trials to run: those without a row, and the finished ones to run again (their
    rows are dropped from the store)."""
    done = store.finished()

    def again(t: Trial) -> bool:
        row = done[t.trial_id]
        return (retry_errors and is_error(row["status"])) or (rerun is not None and rerun(t, row))

    store.drop({t.trial_id for t in trials if t.trial_id in done and again(t)})
    done = store.finished()
    return [t for t in trials if t.trial_id not in done]


def run_trials(
    trials: Sequence[Trial],
    store: ResultsStore | str | Path,
    fn: TrialFunction = experiment_metrics,
    *,
    cluster: Cluster | None = None,
    client: Client | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    in_process: bool = False,
    progress: bool = True,
    retry_errors: bool = False,
    rerun: Rerun | None = None,
    echo: Callable[[str], None] | None = None,
    on_row: Callable[[Trial, dict[str, Any]], None] | None = None,
    desc: str = "trials",
    detail: str = "",
) -> RunReport:
    """Runs ``fn(trial)`` for each trial without a row in ``store``; returns every row.

    Args:
        trials: what to run (ids must be unique; they are the resume keys).
        store: the results table (a ``ResultsStore`` or the path of its CSV).
        fn: the trial function, ``fn(trial) -> dict`` of scalars and strings; run on the
            workers, so it must be importable there (a module-level function or a
            ``functools.partial`` of one). An exception becomes an error row.
        cluster: where to run (kept open for the caller's next call); without one,
            ``client``, ``scheduler``, ``workers`` and ``in_process`` make a ``Cluster``
            for this call, closed at its end.
        retry_errors: run the trials whose row is an error again.
        rerun: ``rerun(trial, row)`` True runs that finished trial again (e.g. its files
            are gone; ``lambda t, r: True`` re-runs everything).
        echo: called with one line saying what will run where.
        on_row: called in this process with each new row, as it is stored.
        desc, detail: the progress bar's label; ``detail`` follows the trial count in
            the ``echo`` line (e.g. " (9 points)").
    """
    store = store if isinstance(store, ResultsStore) else ResultsStore(Path(store))
    todo = pending(trials, store, retry_errors, rerun)
    with contextlib.ExitStack() as stack:
        if cluster is None:
            cluster = Cluster(workers, scheduler, client=client, in_process=in_process)
            stack.enter_context(cluster)
        if echo is not None:
            echo(
                f"{desc}: {len(trials)} trials{detail}, {len(trials) - len(todo)} already in "
                f"{store.path}, {len(todo)} to run" + (f" on {cluster.describe()}" if todo else "")
            )
        if todo:
            bar = stack.enter_context(_progress_bar(len(todo), desc, progress))
            errors = 0
            # Closed on the way out (Ctrl-C too): what is still queued is cancelled.
            results = stack.enter_context(contextlib.closing(cluster.map(fn, todo)))
            for trial, metrics in results:
                row = trial_row(trial, metrics)
                store.add(row)
                if is_error(row["status"]):
                    errors += 1
                    bar.set_postfix(errors=errors)
                bar.update()
                if on_row is not None:
                    on_row(trial, row)
    finished = store.finished()
    rows = [{k: finished[t.trial_id].get(k) for k in store.header} for t in trials]
    return RunReport(list(trials), rows, len(todo), len(trials) - len(todo), store.path)


def _progress_bar(total: int, desc: str, progress: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="trial",
        desc=desc,
        file=sys.stderr,
        disable=None if progress else True,  # None: only on a terminal.
    )

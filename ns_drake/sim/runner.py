"""What every diagram script shares: the command line, simulating, logging, results.

The command-line contract (shared/design.md): ``--out DIR``, ``--duration S``,
``--meshcat``, ``--record FILE.html``, ``--set key=value`` (repeatable), ``--scenario
FILE.yaml``. A bad input exits with status 2 and one line naming the key before anything
is simulated; a run that ends in a safe stop or an exception still writes
``metrics.json`` and ``log.npz`` (atomically) with its ``status`` and exits 0 (a crash
inside the simulator is reported as ``status: "error: ..."``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat, StartMeshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from ns_drake.config.scenario import Scenario, ScenarioError, load_scenario, scenario_to_yaml


def add_common_arguments(parser: argparse.ArgumentParser, name: str) -> None:
    """Adds the design doc's common flags; ``name`` gives the default output folder."""
    parser.add_argument("--out", type=Path, default=Path("results") / name, help="output dir")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds")
    parser.add_argument("--meshcat", action="store_true", help="live Meshcat; waits at end")
    parser.add_argument("--record", type=Path, default=None, help="write a Meshcat HTML replay")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario override, dotted key (repeatable), e.g. controller.T=0.2",
    )
    parser.add_argument("--scenario", type=Path, default=None, help="YAML merged over defaults")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def scenario_from_args(args: argparse.Namespace, name: str, extra: list[str] = ()) -> Scenario:
    """Loads the scenario for a script; a bad input exits 2 with one line naming the key."""
    overrides = list(extra) + list(args.set)
    if args.duration is not None:
        overrides.append(f"duration_s={args.duration!r}")
    try:
        return load_scenario(name, scenario_file=args.scenario, overrides=overrides)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None


def make_meshcat(args: argparse.Namespace) -> Meshcat | None:
    """A Meshcat instance when the run is watched live or recorded."""
    if not (args.meshcat or args.record):
        return None
    meshcat = StartMeshcat()
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


@dataclass
class Logs:
    """Named VectorLogSinks, read into arrays after a run."""

    sinks: dict[str, VectorLogSink] = field(default_factory=dict)

    def add(self, builder: DiagramBuilder, name: str, port: OutputPort, period: float) -> None:
        self.sinks[name] = LogVectorOutput(port, builder, period)

    def arrays(self, diagram: Diagram, root_context) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name, sink in self.sinks.items():
            log = sink.FindLog(root_context)  # FindLog takes the root context.
            out[f"{name}_t"] = np.array(log.sample_times())
            out[name] = np.array(log.data()).T
        return out


def _atomic_write(path: Path, write: Callable[[Any], None], mode: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files; results are for everyone to read.
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_results(
    out: Path, metrics: dict[str, Any], log: dict[str, np.ndarray], scenario: Scenario
) -> None:
    """Writes metrics.json, log.npz and the scenario used, each atomically."""
    _atomic_write(out / "log.npz", lambda f: np.savez_compressed(f, **log), "wb")
    _atomic_write(out / "scenario.yaml", lambda f: f.write(scenario_to_yaml(scenario)), "w")
    text = json.dumps(_jsonable(metrics), indent=2, sort_keys=True) + "\n"
    _atomic_write(out / "metrics.json", lambda f: f.write(text), "w")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None  # JSON has no NaN; null marks a measure that could not be computed.
    return value


@dataclass
class RunOutcome:
    """What a simulation run ended with."""

    status: str
    sim_time_s: float
    wall_time_s: float
    simulator: Simulator

    @property
    def context(self):
        """The root context as the run left it (read logs from this one)."""
        return self.simulator.get_context()


def simulate(
    diagram: Diagram,
    root_context,
    duration: float,
    *,
    seed: int = 0,
    progress: bool = True,
    stop_check: Callable[[Any], str | None] | None = None,
    meshcat: Meshcat | None = None,
    record: Path | None = None,
    setup: Callable[[Any], None] | None = None,
) -> RunOutcome:
    """Simulates to ``duration``; never raises for a fault inside the run.

    ``stop_check(root_context)`` is called by the simulator monitor at each step; a
    non-None string stops the run with that status (e.g. a safety monitor's reason).
    ``setup(root_context)`` runs after the random context is set and before Initialize,
    to set initial states. Ctrl-C ends the run with status ``"interrupted"``.
    """
    simulator = Simulator(diagram, root_context)
    # The simulator owns the context from here on; use its handle.
    root_context = simulator.get_mutable_context()
    diagram.SetRandomContext(root_context, RandomGenerator(seed))
    if setup is not None:
        setup(root_context)
    bar = None
    if progress and duration >= 2.0:
        from tqdm import tqdm  # Imported lazily: only runs long enough to watch need it.

        bar = tqdm(
            total=round(duration, 3),
            unit="sim s",
            leave=False,
            file=sys.stderr,
            disable=not sys.stderr.isatty(),
        )
    status = {"value": "ok"}

    def monitor(context) -> EventStatus:
        # Redraw the bar every 0.1 simulated seconds, not at every step.
        if bar is not None and context.get_time() - bar.n >= 0.1:
            bar.n = round(context.get_time(), 3)
            bar.refresh()
        if stop_check is not None:
            reason = stop_check(context)
            if reason is not None:
                status["value"] = reason
                return EventStatus.ReachedTermination(diagram, reason)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    if meshcat is not None and record is not None:
        meshcat.StartRecording(set_visualizations_while_recording=True)
    start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except KeyboardInterrupt:
        status["value"] = "interrupted"
    except RuntimeError as e:
        status["value"] = f"error: {str(e).splitlines()[0][:200]}"
    wall = time.perf_counter() - start
    if bar is not None:
        bar.close()
    if meshcat is not None and record is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        record.parent.mkdir(parents=True, exist_ok=True)
        record.write_text(meshcat.StaticHtml())
    return RunOutcome(status["value"], root_context.get_time(), wall, simulator)


def wait_for_user(meshcat: Meshcat | None, args: argparse.Namespace) -> None:
    """With ``--meshcat``, keeps the server up until the user presses Enter (or Ctrl-C)."""
    if meshcat is None or not args.meshcat or not sys.stdin.isatty():
        return
    try:
        input(f"Meshcat at {meshcat.web_url()}; press Enter to quit. ")
    except (EOFError, KeyboardInterrupt):
        pass

"""The one simulation loop: every diagram of ns_drake (and any user diagram) runs here.

``simulate`` never raises for a fault inside the run: a stop condition, an exception of the
simulator or Ctrl-C ends it with a ``status`` string, and the caller still has the context
to read logs from.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, EventStatus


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


class RunMonitor(Protocol):
    """A system of the diagram that says when a run is over (e.g. a ``SafetyMonitor``)."""

    def GetMyContextFromRoot(self, root_context: Any) -> Any: ...  # noqa: N802 (Drake's)

    def run_finished(self, context: Any) -> str | None:
        """The reason to end the run, read from the system's own context; None: go on."""


def simulate(
    diagram: Diagram,
    duration: float,
    *,
    seed: int = 0,
    config: SimulatorConfig | None = None,
    progress: bool = True,
    setup: Callable[[Any], None] | None = None,
    stop_check: RunMonitor | Callable[[Any], str | None] | None = None,
    meshcat: Meshcat | None = None,
    record: Path | None = None,
) -> RunOutcome:
    """Simulates ``diagram`` from a fresh context to ``duration``.

    Args:
        diagram: any built Diagram.
        duration: simulated seconds.
        seed: the random context (``SetRandomContext``: sensor noise, ...) comes from it.
        config: applied with ``ApplySimulatorConfig`` (the scenario's ``simulator``).
        progress: a progress bar on a terminal for runs of 2 s or longer.
        setup: ``setup(root_context)`` runs after the random context is set and before
            Initialize, e.g. to set the arm's start positions.
        stop_check: runs at every step (the simulator's monitor); a string ends the run with
            that status (e.g. a safety monitor's reason). Either a ``RunMonitor`` system
            of ``diagram`` (its ``run_finished`` reads its own context, looked up once per
            run: it lives as long as the root context the simulator owns) or a callable
            ``stop_check(root_context)``.
        meshcat, record: with both, the run is recorded and written to ``record`` as a
            self-contained HTML replay.

    Returns:
        The outcome; ``status`` is ``"ok"``, the stop reason, ``"interrupted"`` (Ctrl-C) or
        ``"error: ..."`` (an exception inside the simulator).
    """
    simulator = Simulator(diagram)
    if config is not None:
        ApplySimulatorConfig(config, simulator)
    root_context = simulator.get_mutable_context()
    diagram.SetRandomContext(root_context, RandomGenerator(seed))
    if setup is not None:
        setup(root_context)
    bar = _progress_bar(duration) if progress else None
    status = {"value": "ok"}
    check = _bind_stop_check(stop_check, root_context)
    succeeded = EventStatus.Succeeded()  # Returned by value: one object serves every step.

    def monitor(context) -> EventStatus:
        # Redraw the bar every 0.1 simulated seconds, not at every step.
        if bar is not None and context.get_time() - bar.n >= 0.1:
            bar.n = round(context.get_time(), 3)
            bar.refresh()
        if check is not None:
            reason = check(context)
            if reason is not None:
                status["value"] = reason
                return EventStatus.ReachedTermination(diagram, reason)
        return succeeded

    simulator.set_monitor(monitor)
    recording = meshcat is not None and record is not None
    if recording:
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
    if recording:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        Path(record).parent.mkdir(parents=True, exist_ok=True)
        Path(record).write_text(meshcat.StaticHtml())
    return RunOutcome(status["value"], root_context.get_time(), wall, simulator)


def _bind_stop_check(stop_check, root_context) -> Callable[[Any], str | None] | None:
    """``stop_check`` as a callable of the root context; a ``RunMonitor``'s own context is
    looked up here, once, instead of at every step."""
    if stop_check is None or not hasattr(stop_check, "run_finished"):
        return stop_check
    finished, own = stop_check.run_finished, stop_check.GetMyContextFromRoot(root_context)
    return lambda _root_context: finished(own)


def _progress_bar(duration: float):
    if duration < 2.0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm  # Imported lazily: only runs long enough to watch need it.

    return tqdm(total=round(duration, 3), unit="sim s", leave=False, file=sys.stderr)

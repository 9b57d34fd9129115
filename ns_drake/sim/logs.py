"""Named signal logs of a diagram, read back into plain arrays after a run."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

# Sampling period of every experiment log (500 Hz; README, log.npz).
LOG_PERIOD_S = 0.002


@dataclass
class Logs:
    """Named VectorLogSinks; ``arrays`` gives ``name`` (samples x size) and ``name_t``."""

    sinks: dict[str, VectorLogSink] = field(default_factory=dict)

    def add(
        self, builder: DiagramBuilder, name: str, port: OutputPort, period: float = LOG_PERIOD_S
    ) -> None:
        self.sinks[name] = LogVectorOutput(port, builder, period)

    def arrays(self, root_context) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name, sink in self.sinks.items():
            log = sink.FindLog(root_context)  # FindLog takes the root context.
            out[f"{name}_t"] = np.array(log.sample_times())
            out[name] = np.array(log.data()).T
        return out

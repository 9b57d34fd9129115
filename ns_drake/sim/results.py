"""Result files of a run, each written atomically: metrics.json, log.npz, scenario.yaml."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ns_drake.config import Scenario, scenario_to_yaml


def atomic_write(path: Path, write: Callable[[Any], None], mode: str = "w") -> None:
    """Writes through a temporary file in the same folder and renames it over ``path``,
    so a reader never sees a half-written file (an interrupted run leaves the old one)."""
    path = Path(path)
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


def write_json(path: Path, value: Any) -> None:
    """``value`` as indented, key-sorted JSON (NaN and inf become null), atomically."""
    text = json.dumps(jsonable(value), indent=2, sort_keys=True) + "\n"
    atomic_write(path, lambda f: f.write(text))


def write_results(
    out: Path, metrics: dict[str, Any], log: dict[str, np.ndarray], scenario: Scenario
) -> None:
    """Writes OUT/metrics.json, OUT/log.npz and OUT/scenario.yaml (the scenario used)."""
    out = Path(out)
    atomic_write(out / "log.npz", lambda f: np.savez_compressed(f, **log), "wb")
    atomic_write(out / "scenario.yaml", lambda f: f.write(scenario_to_yaml(scenario)))
    write_json(out / "metrics.json", metrics)


def jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars unwrapped, NaN/inf as None (a measure that could
    not be computed), tuples as lists."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value

"""What a study varies: ``--param`` specs, random designs, surface jitter, and cell values.

``KEY=LO:HI:N`` is ``linspace(LO, HI, N)``, ``KEY=V1,V2,...`` a list (numbers, booleans or
choices such as ``position,force``); a ``Param`` holds the grid values and, for a range,
the bounds that random designs draw from. Only the syntax is checked here; the scenario
schema checks keys and values when a study is planned (``ns_drake.studies.sweep.plan``).

The same text form serves the trials' overrides and the results file's cells:
``format_value`` writes floats by ``repr`` and ``parse_value`` reads them back bit for
bit, so a value that went through ``results.csv`` is the value the trial ran with.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
import typing
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ns_drake.config import Scenario

SURFACE_KEY = "environment.surface_offset_m"
# The study sets the seed of every trial; a --param or --set on it would be overwritten.
PER_TRIAL_KEYS = ("seed",)
_INT = re.compile(r"^[-+]?\d+$")


class SweepError(ValueError):
    """A study is malformed (``--param`` syntax, counts, measure); one line naming it."""


# ---------------------------------------------------------------------------------------
# Values: the text of a spec item, an override and a results cell.


def parse_value(text: str) -> Any:
    """A list item or results cell as bool, int, float or str (what the text looks like);
    the empty cell is None (a column this row does not have)."""
    if text == "":
        return None
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def format_value(value: Any) -> str:
    """The inverse of ``parse_value``; floats by repr so they read back bit for bit."""
    if isinstance(value, np.generic):
        value = value.item()  # numpy 2 reprs scalars as np.float64(...).
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int | str):
        return str(value)
    return json.dumps(value)


def override(key: str, value: Any) -> str:
    """``key=value`` for load_scenario; a string is quoted so YAML keeps it a string."""
    if isinstance(value, str):
        return f"{key}={json.dumps(value)}"
    return f"{key}={format_value(value)}"


def schema_type(key: str) -> Any:
    """The Scenario field type at a dotted key, or None if there is no such leaf."""
    tp: Any = Scenario
    for part in key.split("."):
        if not dataclasses.is_dataclass(tp):
            return None
        hints = typing.get_type_hints(tp)
        if part not in hints:
            return None
        tp = hints[part]
    return tp


def dedupe(items: Iterable[Any]) -> list[Any]:
    """The items in order, each once (values may be unhashable, e.g. points as dicts)."""
    out: list[Any] = []
    for item in items:
        if item not in out:
            out.append(item)
    return out


# ---------------------------------------------------------------------------------------
# Swept keys.


@dataclass(frozen=True)
class Param:
    """One swept scenario key: its grid values and, for a ``LO:HI:N`` range, its bounds.

    Random sampling draws uniformly within ``bounds`` for a range and uniformly among
    ``values`` for a list (a list may hold choices such as ``position,force``).
    """

    key: str
    values: tuple[Any, ...]
    bounds: tuple[float, float] | None = None
    integer: bool = False

    def sample(self, rng: np.random.Generator) -> Any:
        """One random value of this key (a random design's coordinate)."""
        if self.bounds is None:
            return self.values[int(rng.integers(len(self.values)))]
        lo, hi = self.bounds
        if self.integer:
            return int(rng.integers(math.ceil(lo), math.floor(hi) + 1))
        return float(rng.uniform(lo, hi))


def parse_param(text: str) -> Param:
    """``KEY=LO:HI:N`` (linspace) or ``KEY=V1,V2,...`` (a list) as a Param.

    Only the syntax is checked here; ``plan`` checks keys and values against the schema.
    Raises:
        SweepError: one line naming the key.
    """
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise SweepError(f"--param {text!r}: expected KEY=LO:HI:N or KEY=V1,V2,...")
    if key in PER_TRIAL_KEYS:
        raise SweepError(f"{key}: is set per trial (--seed, --trials), not by --param")
    tp = schema_type(key)
    integer = tp is int
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        if len(parts) != 3:
            raise SweepError(f"{key}: range {spec!r} must be LO:HI:N")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise SweepError(f"{key}: range {spec!r}: LO and HI must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SweepError(f"{key}: range {spec!r}: LO and HI must be finite")
        if not _INT.match(parts[2]) or int(parts[2]) < 1:
            raise SweepError(f"{key}: range {spec!r}: N must be a whole number >= 1")
        values: list[Any] = np.linspace(lo, hi, int(parts[2])).tolist()
        if integer:
            values = dedupe(round(v) for v in values)
        return Param(key, tuple(values), (min(lo, hi), max(lo, hi)), integer)
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise SweepError(f"{key}: empty value in list {spec!r}")
    values = [parse_value(s) for s in items]
    if tp is float:
        # 1 and 1.0 are the same gain: one trial identity and one CSV spelling.
        values = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in values]
    return Param(key, tuple(dedupe(values)), None, integer)


def grid_points(params: typing.Sequence[Param]) -> list[dict[str, Any]]:
    """Every combination of the params' values, the first key varying slowest."""
    keys = [p.key for p in params]
    combos = itertools.product(*(p.values for p in params))
    return dedupe(dict(zip(keys, combo, strict=True)) for combo in combos)


def random_points(params: typing.Sequence[Param], n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` seeded random points (uniform within each key's range or list)."""
    rng = np.random.default_rng(seed)
    return dedupe({p.key: p.sample(rng) for p in params} for _ in range(n))


def surface_jitter(seed: int, jitter_m: float) -> float:
    """The surface shift of the trial with this seed, uniform in [-jitter_m, jitter_m].

    Depends on the seed only, so the same trial index sees the same surface at every point
    (and the stream differs from the one Drake draws sensor noise from with this seed).
    """
    if jitter_m <= 0.0:
        return 0.0
    return float(np.random.default_rng([seed, 0x5EED]).uniform(-jitter_m, jitter_m))

"""A study's results as pandas DataFrames: the resumable table, summaries and grids.

What: ``ResultsStore`` is ``OUT/results.csv`` held as a DataFrame of text cells, one row
per finished trial, rewritten atomically (a temporary file renamed over it) each time a
trial finishes, so an interrupted study loses at most the trials that were running and a
reader never sees half a file. ``summarize`` groups the rows by the study's keys (the
mean, sample std, min and max over the seeds of each point); ``grid`` pivots a summary
into the table a heat map draws.

Why text cells: a cell is written by ``format_value`` (floats by repr) and read back by
``parse_value``, so a row read from the file has the very values (and Python types) that
the trial returned, which is what a resumed study, the serial-equals-distributed check and
a re-run of ``--measure`` compare. Rows of other studies in the same file are kept; a
trial that brings a new column (a new measure, another study's parameter) widens the table.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ns_drake.sim.results import atomic_write
from ns_drake.studies.params import SweepError, format_value, parse_value
from ns_drake.studies.trials import ID_COLUMNS, Trial, is_error

RESULTS_CSV = "results.csv"
SUMMARY_COLUMNS = ("trials", "n", "mean", "std", "min", "max")


def _write_csv(path: Path, frame: pd.DataFrame) -> None:
    """``frame`` (text cells) as CSV through a temporary file renamed over ``path``."""
    text = frame.to_csv(index=False, lineterminator="\n")
    atomic_write(Path(path), lambda f: f.write(text))


def _read_csv(path: Path) -> pd.DataFrame:
    """The cells of a CSV file as text ("" for an empty or missing cell)."""
    return pd.read_csv(path, dtype=str, keep_default_na=False, na_filter=False, on_bad_lines="skip")


class ResultsStore:
    """``results.csv`` as a DataFrame of text cells; a row is added as its trial finishes.

    A row without ``trial_id`` or ``status`` (a line of a file cut off by a crash of an
    older, appending writer) does not count as finished and is dropped.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.frame = pd.DataFrame(columns=["trial_id", "status"], dtype=str)
        if self.path.exists():
            frame = _read_csv(self.path)
            for column in ("trial_id", "status"):
                if column not in frame:
                    frame[column] = ""
            keep = (frame["trial_id"] != "") & (frame["status"] != "")
            self.frame = frame[keep].reset_index(drop=True)

    @property
    def header(self) -> list[str]:
        """The columns of the table, ``status`` last."""
        return list(self.frame.columns)

    def rows(self) -> list[dict[str, Any]]:
        """Every row with every column of the table, cells parsed (empty is None)."""
        return [{k: parse_value(v) for k, v in r.items()} for r in self.frame.to_dict("records")]

    def finished(self) -> dict[str, dict[str, Any]]:
        """trial_id -> its (last) row, parsed."""
        return {r["trial_id"]: r for r in self.rows()}

    def add(self, row: dict[str, Any]) -> None:
        """Adds one trial's row (any values; new columns go before ``status``); saves."""
        cells = pd.DataFrame([{k: format_value(v) for k, v in row.items()}], dtype=str)
        frame = pd.concat([self.frame, cells], ignore_index=True).fillna("")
        columns = [c for c in frame.columns if c != "status"] + ["status"]
        self.frame = frame[columns]
        self.save()

    def drop(self, trial_ids: Collection[str]) -> None:
        """Forgets the rows of these trials (to run them again); saves if any went."""
        keep = ~self.frame["trial_id"].isin(list(trial_ids))
        if not keep.all():
            self.frame = self.frame[keep].reset_index(drop=True)
            self.save()

    def save(self) -> None:
        _write_csv(self.path, self.frame)


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results.csv with cells parsed back (floats bit for bit)."""
    return ResultsStore(Path(path)).rows()


def results_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """Rows as a DataFrame of Python values (object columns: an int stays an int)."""
    return pd.DataFrame(list(rows), dtype=object)


# ---------------------------------------------------------------------------------------
# Summaries.


def finite_float(value: Any) -> float:
    """A finite number as float, anything else (None, a string, NaN, bool) as NaN."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return math.nan
    return float(value) if math.isfinite(value) else math.nan


def known_measures(rows: Sequence[dict[str, Any]], not_measures: Collection[str]) -> list[str]:
    """The columns that hold a finite number in some row, identity columns excepted."""
    skip = {"seed", "surface_offset_m", *ID_COLUMNS, *not_measures}
    return sorted({k for r in rows for k, v in r.items() if not math.isnan(finite_float(v))} - skip)


def summarize(
    trials: Sequence[Trial], rows: Sequence[dict[str, Any]], measure: str
) -> pd.DataFrame:
    """Mean, sample std, min and max of ``measure`` over the trials of each point.

    One row per distinct point in plan order: the point's keys, then ``trials`` (how many
    ran there), ``n`` (how many have a finite value), ``mean``, ``std`` (0 for one value),
    ``min`` and ``max`` (NaN where ``n`` is 0).

    Raises:
        SweepError: no row has the measure, although some trial did not fail.
    """
    keys = list(dict.fromkeys(k for t in trials for k, _ in t.params))
    if not any(measure in r for r in rows) and not all(is_error(r.get("status")) for r in rows):
        known = known_measures(rows, keys)
        raise SweepError(
            f"--measure {measure}: not a measure of this study; results are in "
            f"{RESULTS_CSV}; known: {', '.join(known)}"
        )
    points = [dict(t.params) for t in trials]
    frame = pd.DataFrame(
        {k: [p.get(k) for p in points] for k in keys}, index=range(len(points)), dtype=object
    )
    codes: dict[tuple, int] = {}  # point -> its number, in plan order
    frame["_point"] = [codes.setdefault(tuple(p.items()), len(codes)) for p in points]
    frame["_value"] = [finite_float(r.get(measure)) for r in rows]
    groups = frame.groupby("_point", sort=False)
    stats = groups["_value"].agg(["size", "count", "mean", "std", "min", "max"])
    stats.loc[stats["count"] == 1, "std"] = 0.0
    stats.columns = list(SUMMARY_COLUMNS)
    summary = groups[keys].first() if keys else pd.DataFrame(index=stats.index)
    return pd.concat([summary, stats], axis=1).reset_index(drop=True)


def write_summary(summary: pd.DataFrame, measure: str, out: Path) -> Path:
    """``OUT/summary_<measure>.csv``: the summary's cells as ``format_value`` writes them."""
    path = Path(out) / f"summary_{measure}.csv"
    _write_csv(path, summary.map(format_value))
    return path


def grid(summary: pd.DataFrame, x: str, y: str, xs: Sequence, ys: Sequence, value: str):
    """``summary[value]`` pivoted to a ``len(ys) x len(xs)`` array (NaN where no point)."""
    table = summary.pivot(index=y, columns=x, values=value)
    return table.reindex(index=list(ys), columns=list(xs)).to_numpy(dtype=float)

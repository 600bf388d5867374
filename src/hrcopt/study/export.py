"""Export of a study database: one CSV and one Parquet file per table (participants, sessions,
puzzles, turns), timestamps also given as ISO 8601 UTC text."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hrcopt.errors import HrcoptError
from hrcopt.study.storage import TABLES, StudyStore

FORMATS = ("csv", "parquet")
_TIMES = ("created_at", "started_at", "finished_at", "human_turn_started_at", "turn_started_at", "acted_at", "committed_at")


def table_frame(store: StudyStore, table: str) -> pd.DataFrame:
    """A table of the study as a DataFrame (epoch-second columns get an ``_iso`` twin)."""
    rows = store.table(table)
    frame = pd.DataFrame(rows)
    if frame.empty:
        columns = [r["name"] for r in store.query(f"PRAGMA table_info({table})")]  # table is checked by store.table
        frame = pd.DataFrame(columns=columns)
    for col in _TIMES:
        if col in frame.columns:
            frame[f"{col}_iso"] = pd.to_datetime(frame[col].astype("float64"), unit="s", utc=True).map(
                lambda t: None if pd.isna(t) else t.isoformat())
    return frame


def export_study(store: StudyStore, out: str | Path, formats: tuple[str, ...] = FORMATS) -> list[Path]:
    """Write every table to ``out`` (created if needed) in each format; returns the paths."""
    for f in formats:
        if f not in FORMATS:
            raise HrcoptError(f"unknown export format {f!r}; expected one of {', '.join(FORMATS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for table in TABLES:
        frame = table_frame(store, table)
        if "csv" in formats:
            path = out / f"{table}.csv"
            frame.to_csv(path, index=False)
            written.append(path)
        if "parquet" in formats:
            path = out / f"{table}.parquet"
            frame.to_parquet(path, index=False)
            written.append(path)
    return written

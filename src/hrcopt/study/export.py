"""Export of a study database: one CSV and one Parquet file per table (participants, sessions,
puzzles, turns), timestamps also given as ISO 8601 UTC text. The participants' access keys
(what lets someone play as that participant) are left out unless asked for."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hrcopt.errors import HrcoptError
from hrcopt.files import atomic_write, whole_folder
from hrcopt.study.storage import TABLES, StudyStore

FORMATS = ("csv", "parquet")
_TIMES = ("created_at", "started_at", "finished_at", "human_turn_started_at", "turn_started_at", "acted_at", "committed_at")


#: columns left out of an export unless ``include_access_keys``
SECRET_COLUMNS = ("access_key",)


def table_frame(store: StudyStore, table: str, include_access_keys: bool = False) -> pd.DataFrame:
    """A table of the study as a DataFrame (epoch-second columns get an ``_iso`` twin)."""
    columns = store.columns(table)
    frame = pd.DataFrame(store.table(table), columns=columns)
    if not include_access_keys:
        frame = frame.drop(columns=[c for c in SECRET_COLUMNS if c in frame.columns])
    for col in _TIMES:
        if col in frame.columns:
            frame[f"{col}_iso"] = pd.to_datetime(frame[col].astype("float64"), unit="s", utc=True).map(
                lambda t: None if pd.isna(t) else t.isoformat())
    return frame


def export_study(store: StudyStore, out: str | Path, formats: tuple[str, ...] = FORMATS,
                 include_access_keys: bool = False) -> list[Path]:
    """Write every table to ``out`` in each format, the folder as a whole
    (:func:`hrcopt.files.whole_folder`: created if needed, replaced once complete); returns the paths."""
    for f in formats:
        if f not in FORMATS:
            raise HrcoptError(f"unknown export format {f!r}; expected one of {', '.join(FORMATS)}")
    with store.snapshot():  # one state of the study for every table, even while turns are being recorded
        frames = {table: table_frame(store, table, include_access_keys) for table in TABLES}
    with whole_folder(out) as new:
        written = []
        for table, frame in frames.items():
            if "csv" in formats:
                written.append(atomic_write(new.path / f"{table}.csv", lambda p, f=frame: f.to_csv(p, index=False)))
            if "parquet" in formats:
                written.append(atomic_write(new.path / f"{table}.parquet", lambda p, f=frame: f.to_parquet(p, index=False)))
    return new.final(written)

"""Results tables of a configuration of the paper's grid (Sec. 5.4): the published columns of
the authors' ``results.txt`` (a text grid), plus CSV and Parquet with machine-friendly column
names.

Every file is written to a temporary file in the same folder and then renamed, so an
interrupted run never leaves a half-written table behind. pandas is imported only to build
the frames (CSV, Parquet); the text grid of a command's output needs none.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hrcopt.files import atomic_write
from hrcopt.sim.result import PointResult

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["PUBLISHED_COLUMNS", "MACHINE_COLUMNS", "Table", "results_frame", "published_frame", "published_table",
           "text_grid", "write_tables"]

#: The authors' column titles, in their order (results.txt, construction_game.py).
PUBLISHED_COLUMNS = (
    "I1 and I2", "average time with C3", "average time with C1", "time improvement", "Human errors improvement",
    "std of time with C3", "std of time with C1", "maximum time with C3", "minimum time with C3",
    "maximum time with C1", "minimum time with C1",
)
#: The same columns under our names (CSV, Parquet), with I3, the games and the raw error ratio.
MACHINE_COLUMNS = (
    "I1", "I2", "I3", "c3_mean", "c1_mean", "time_improvement", "human_error_reduction", "c3_std", "c1_std",
    "c3_max", "c3_min", "c1_max", "c1_min", "games", "error_ratio",
)
#: The Monte Carlo figures of a point that carry a standard error (Eq. 16 by the delta method):
#: (machine column, label, unit).
ESTIMATED_FIGURES = (
    ("c3_mean", "C3", " s"), ("c1_mean", "C1", " s"), ("time_improvement", "time improvement", " %"),
    ("human_error_reduction", "human errors improvement", " %"),
)


def results_frame(points: Sequence[PointResult]) -> pd.DataFrame:
    """One row per point, MACHINE_COLUMNS (min/max and games are empty for exact results)."""
    import pandas as pd

    rows = [{
        "I1": p.i1, "I2": p.i2, "I3": round(p.i3, 10), "c3_mean": p.c3_mean, "c1_mean": p.c1_mean,
        "time_improvement": p.time_improvement, "human_error_reduction": p.human_error_reduction,
        "c3_std": p.c3_std, "c1_std": p.c1_std, "c3_max": p.c3_max, "c3_min": p.c3_min, "c1_max": p.c1_max,
        "c1_min": p.c1_min, "games": p.games, "error_ratio": p.error_ratio,
    } for p in points]
    frame = pd.DataFrame(rows, columns=list(MACHINE_COLUMNS))
    for col in ("c3_max", "c3_min", "c1_max", "c1_min", "games"):
        frame[col] = pd.to_numeric(frame[col], errors="coerce").astype("Float64" if col != "games" else "Int64")
    return frame


def _label(x: float) -> str:
    return f"{x:g}"


def _cell(value: object) -> str:
    if value is None or (isinstance(value, float) and value != value):
        return ""
    if isinstance(value, float):
        if value.is_integer() and abs(value) < 1e15:
            return f"{value:.1f}" if value == 0 else f"{value:g}"
        return f"{value:.12g}"
    return str(value)


class Table:
    """A table as plain rows: ``columns`` and ``rows`` (what :func:`text_grid` draws, like a
    DataFrame's columns and rows)."""

    def __init__(self, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        self.columns = list(columns)
        self.rows = [list(r) for r in rows]


def published_table(points: Sequence[PointResult]) -> Table:
    """The authors' table: PUBLISHED_COLUMNS, one row per point ("I1 : 0.1 and I2 : 0.2")."""
    rows = [[f"I1 : {_label(p.i1)} and I2 : {_label(p.i2)}", p.c3_mean, p.c1_mean, p.time_improvement,
             p.human_error_reduction, p.c3_std, p.c1_std, p.c3_max, p.c3_min, p.c1_max, p.c1_min] for p in points]
    return Table(PUBLISHED_COLUMNS, rows)


def published_frame(points: Sequence[PointResult]) -> pd.DataFrame:
    """:func:`published_table` as a DataFrame."""
    import pandas as pd

    table = published_table(points)
    return pd.DataFrame(table.rows, columns=table.columns)


def text_grid(frame: pd.DataFrame | Table) -> str:
    """A plain-text grid (the layout of the authors' results.txt): header row, then every row
    framed by +---+ lines. ``frame``: a DataFrame or a :class:`Table`."""
    header = [str(c) for c in frame.columns]
    rows = frame.rows if isinstance(frame, Table) else frame.astype(object).itertuples(index=False, name=None)
    body = [[_cell(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[k]) for r in body)) if body else len(h) for k, h in enumerate(header)]
    rule = "+" + "+".join("-" * (w + 2) for w in widths) + "+"

    def line(cells: list[str]) -> str:
        return "|" + "|".join(f" {c:<{w}} " for c, w in zip(cells, widths)) + "|"

    out = [rule, line(header), rule]
    for r in body:
        out += [line(r), rule]
    return "\n".join(out) + "\n"


def write_tables(points: Sequence[PointResult], folder: Path, stem: str) -> dict[str, Path]:
    """Write ``stem``.txt (published grid), .csv and .parquet into ``folder``; return the paths."""
    folder = Path(folder)
    machine = results_frame(points)
    grid = text_grid(published_table(points))
    return {
        "txt": atomic_write(folder / f"{stem}.txt", lambda p: p.write_text(grid, encoding="utf-8")),
        "csv": atomic_write(folder / f"{stem}.csv", lambda p: machine.to_csv(p, index=False)),
        "parquet": atomic_write(folder / f"{stem}.parquet", lambda p: machine.to_parquet(p, index=False)),
    }

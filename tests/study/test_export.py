"""The study exported (:mod:`hrcopt.study.export`): every table as CSV and Parquet, every row."""

from __future__ import annotations

import pandas as pd

from hrcopt.study.export import export_study
from tests.study.helpers import PUZZLES, TABLE3_MOVES, one_session, play_moves


def test_export_writes_csv_and_parquet_with_every_row(study, tmp_path):
    _, sid = one_session(study)
    play_moves(study, sid, TABLE3_MOVES)
    paths = export_study(study.store, tmp_path / "out")
    assert {p.name for p in paths} == {f"{t}.{f}" for t in ("participants", "sessions", "puzzles", "turns") for f in ("csv", "parquet")}
    turns = pd.read_parquet(tmp_path / "out" / "turns.parquet")
    assert len(turns) == 3 and list(turns["human_action"]) == ["b", "g", "g"]
    assert len(pd.read_csv(tmp_path / "out" / "turns.csv")) == 3
    assert len(pd.read_csv(tmp_path / "out" / "puzzles.csv")) == len(PUZZLES)

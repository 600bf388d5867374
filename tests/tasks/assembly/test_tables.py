"""The results grid (:mod:`hrcopt.tasks.assembly.tables`): the published columns as text, CSV and Parquet
written and read back, exact results with empty min and max."""

from __future__ import annotations

import pandas as pd
import pytest

from hrcopt.tasks.assembly.tables import PUBLISHED_COLUMNS, published_frame, results_frame, text_grid, write_tables
from hrcopt.tasks.assembly.sweep import paper_configurations, run_sweep


def test_text_grid_has_the_published_columns(small):
    points = small.find(4, 5)
    grid = text_grid(published_frame(points))
    lines = grid.splitlines()
    assert lines[0].startswith("+--") and lines[0] == lines[2] == lines[-1]
    header = [c.strip() for c in lines[1].strip("|").split("|")]
    assert header == list(PUBLISHED_COLUMNS)
    assert len(lines) == 3 + 2 * 65
    assert "| I1 : 1 and I2 : 0 " in grid


def test_csv_and_parquet_round_trip(small, tmp_path):
    points = small.find(4, 5)
    paths = write_tables(points, tmp_path, "cubes4_ratio5")
    csv = pd.read_csv(paths["csv"])
    pq = pd.read_parquet(paths["parquet"])
    assert len(csv) == len(pq) == 65
    assert csv["time_improvement"].tolist() == pytest.approx([p.time_improvement for p in points])
    assert pq["c3_max"].tolist() == [p.c3_max for p in points]
    last = csv.iloc[-1]
    assert (last["I1"], last["I2"], last["time_improvement"]) == pytest.approx((1.0, 0.0, 200 / 3))


def test_exact_results_have_empty_min_max(tmp_path):
    ex = run_sweep(paper_configurations(ratios=(3.0,), cubes=(3,)), exact=True, progress=False)
    frame = results_frame(ex.find(3, 3))
    assert frame["c3_min"].isna().all() and frame["games"].isna().all()

"""Figure 5 read as data: in a study mixing C1 and C2 sessions every bar has its own case's
colour and the legend names each (role, case) that is drawn; the largest mean is marked."""

from __future__ import annotations

import matplotlib.colors as mcolors
import pytest

from hrcopt.report.study import CASE_COLOURS, MAXIMUM, figure5
from hrcopt.study.analysis import PuzzleTimes

MIXED = [PuzzleTimes("puzzle-2", 3, "C2", 140.0, 10.0, "C1", 160.0, 5.0),
         PuzzleTimes("puzzle-2", 2, "C1", 170.0, 8.0, "C2", 150.0, 4.0),
         PuzzleTimes("puzzle-4", 4, "C2", 250.0, 20.0, "C1", 300.0, 10.0)]


def test_figure5_names_each_groups_cases():
    ax = figure5(MIXED).axes[0]
    assert sorted(t.get_text() for t in ax.get_legend().get_texts()) == [
        "deduced (C1)", "deduced (C2)", "measured (C1)", "measured (C2)"]
    bars = sorted((p for p in ax.patches if p.get_gid() != MAXIMUM and p.get_height() > 0), key=lambda p: p.get_x())
    expected = [e for t in MIXED for e in ((t.measured_case, False, t.measured_mean_s), (t.deduced_case, True, t.deduced_mean_s))]
    assert len(bars) == len(expected)
    for bar, (case, hatched, mean) in zip(bars, expected):
        assert mcolors.to_hex(bar.get_facecolor()) == CASE_COLOURS[case]
        assert bool(bar.get_hatch()) is hatched and bar.get_height() == pytest.approx(mean)
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    assert marker.get_ydata()[0] == 300.0


def test_figure5_of_one_case_pair_has_two_legend_entries():
    ax = figure5(MIXED[:1]).axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["measured (C2)", "deduced (C1)"]

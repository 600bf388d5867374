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


@pytest.mark.parametrize("times", [MIXED, MIXED[:1]], ids=["two puzzles", "one puzzle"])
def test_figure5s_title_is_inside_the_canvas_and_its_maximum_label_clear_of_the_star_and_the_error_bar(times):
    """After a draw: the title within the figure (one puzzle makes the narrowest figure), and the
    maximum's label above its star and above the top of its error bar (it was struck through)."""
    from hrcopt.report.study import MAXIMUM_LABEL

    fig = figure5(times)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    title = ax.title.get_window_extent(renderer)
    assert fig.bbox.x0 <= title.x0 and title.x1 <= fig.bbox.x1 and title.y1 <= fig.bbox.y1
    (label,) = [t for t in ax.texts if t.get_gid() == MAXIMUM_LABEL]
    (star,) = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    extent = label.get_window_extent(renderer)
    x, y = star.get_xydata()[0]
    top = max(t.measured_mean_s + t.measured_std_s for t in times if t.measured_mean_s == y) if any(
        t.measured_mean_s == y for t in times) else max(t.deduced_mean_s + t.deduced_std_s for t in times if t.deduced_mean_s == y)
    star_top = ax.transData.transform((x, y))[1] + star.get_markersize() / 72 * fig.dpi / 2
    assert extent.y0 > star_top and extent.y0 > ax.transData.transform((x, top))[1]
    assert fig.bbox.contains(extent.x0, extent.y1) and fig.bbox.contains(extent.x1, extent.y1)

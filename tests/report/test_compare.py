"""The figures of ``hrcopt compare`` read as data: no series hidden under another with its own
legend entry (at 1:1 Eq. 17 of C3 is C1's: one line, both names), no "should be 0" beside a
line that is not 0, and the maximum marked where the table has it."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.report.compare import MAXIMUM, comparison_frame, errors_figure, gaps_by_configuration, gaps_figure, times_figure
from hrcopt.tasks.assembly.compare import compare_grid


@pytest.fixture(scope="module")
def frame():
    return comparison_frame(compare_grid((2,), (1.0, 3.0), (0.0,)))


def legend_labels(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def no_two_lines_alike(ax) -> None:
    lines = [line for line in ax.lines if line.get_gid() != MAXIMUM and len(line.get_xdata()) > 1]
    for k, a in enumerate(lines):
        for b in lines[k + 1:]:
            if len(a.get_ydata()) != len(b.get_ydata()):
                continue
            assert not np.allclose(a.get_ydata(), b.get_ydata(), equal_nan=True), (a.get_label(), b.get_label())


def test_at_1_to_1_eq17_of_c1_and_c3_is_one_line_with_both_names(frame):
    rows = frame[(frame["ratio"] == 1.0)]
    assert np.allclose(rows["eq17_C1_pct"], rows["eq17_C3_pct"]) and rows["eq17_C1_pct"].max() > 40  # the data: equal, not 0
    ax = errors_figure(frame, 2, 1.0, 0.0, "immediate").axes[0]
    no_two_lines_alike(ax)
    labels = legend_labels(ax)
    assert not any("should be 0" in label for label in labels)
    assert any(label.startswith("Eq. 17 of C1's games") and "= Eq. 17 of C3's games" in label for label in labels), labels
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    k = int(np.argmax(rows["eq17_C3_pct"].to_numpy()))
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((k, rows["eq17_C3_pct"].max()))


def test_where_c3_differs_from_c1_each_series_has_its_own_line(frame):
    rows = frame[(frame["ratio"] == 3.0)]
    assert not np.allclose(rows["eq17_C1_pct"], rows["eq17_C3_pct"])
    ax = errors_figure(frame, 2, 3.0, 0.0, "immediate").axes[0]
    no_two_lines_alike(ax)
    assert sum(label.startswith("Eq. 17 of") for label in legend_labels(ax)) == 2


def test_the_times_and_gaps_figures_mark_their_maximum(frame):
    ax = times_figure(frame, None, 2, 3.0, 0.0, "immediate").axes[0]
    rows = frame[frame["ratio"] == 3.0].reset_index(drop=True)
    k = int(np.argmax(rows["gap_C3_optimal_s"].to_numpy()))
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((k, rows["time_C3"][k]))
    assert ax.get_title().startswith("Expected time to completion")
    fig = gaps_figure(gaps_by_configuration(frame), 0.0, "immediate")
    gaps = gaps_by_configuration(frame)
    for ax, column in zip(fig.axes[::2], ("largest_gap_pct", "mean_gap_pct")):
        [box] = [p for p in ax.patches if p.get_gid() == MAXIMUM]
        j = int(np.argmax(gaps.sort_values("ratio")[column].to_numpy()))  # one row of cubes: columns are the ratios
        assert box.get_xy() == pytest.approx((j - 0.5, -0.5))

"""The figures of ``hrcopt compare`` read as data: no series hidden under another with its own
legend entry (at 1:1 Eq. 17 of C3 is C1's: one line, both names), no "should be 0" beside a
line that is not 0, and the maximum marked where the table has it."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.report.compare import (MAXIMUM, comparison_frame, errors_figure, gaps_by_configuration, gaps_figure, i1_groups,
                                   times_figure)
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
    assert any(label.startswith("Eq. 17, C1's games") and "= Eq. 17, C3's games" in label for label in labels), labels
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    k = int(np.argmax(rows["eq17_C3_pct"].to_numpy()))
    x, _ = i1_groups(rows.reset_index(drop=True))
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((x[k], rows["eq17_C3_pct"].max()))


def test_where_c3_differs_from_c1_each_series_has_its_own_line(frame):
    rows = frame[(frame["ratio"] == 3.0)]
    assert not np.allclose(rows["eq17_C1_pct"], rows["eq17_C3_pct"])
    ax = errors_figure(frame, 2, 3.0, 0.0, "immediate").axes[0]
    no_two_lines_alike(ax)
    assert sum(label.startswith("Eq. 17,") for label in legend_labels(ax)) == 2


def test_the_times_and_gaps_figures_mark_their_maximum(frame):
    ax = times_figure(frame, None, 2, 3.0, 0.0, "immediate").axes[0]
    rows = frame[frame["ratio"] == 3.0].reset_index(drop=True)
    k = int(np.argmax(rows["gap_C3_optimal_s"].to_numpy()))
    [marker] = [line for line in ax.lines if line.get_gid() == MAXIMUM]
    x, _ = i1_groups(rows)
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((x[k], rows["time_C3"][k]))
    assert ax.get_title().startswith("Expected time to completion")
    fig = gaps_figure(gaps_by_configuration(frame), 0.0, "immediate")
    gaps = gaps_by_configuration(frame)
    for ax, column in zip(fig.axes[::2], ("largest_gap_pct", "mean_gap_pct")):
        [box] = [p for p in ax.patches if p.get_gid() == MAXIMUM]
        j = int(np.argmax(gaps.sort_values("ratio")[column].to_numpy()))  # one row of cubes: columns are the ratios
        assert box.get_xy() == pytest.approx((j - 0.5, -0.5))


@pytest.mark.parametrize("draw", ["times", "errors"])
def test_one_line_per_i1_group_short_legends_readable_ticks_and_a_box_clear_of_the_points(frame, draw):
    """No line joins the last human of an I1 group to the first of the next (the sawtooth of the
    65 humans in a row): each drawn line's x stays within one group; one tick per I1 group; the
    legend's entries are short; the maximum's box covers no plotted point."""
    from hrcopt.tasks.assembly.figures import MAXIMUM_BOX, box_extent

    fig = times_figure(frame, None, 2, 3.0, 0.0, "immediate") if draw == "times" else errors_figure(frame, 2, 1.0, 0.0, "immediate")
    fig.canvas.draw()
    ax = fig.axes[0]
    rows = frame[(frame["ratio"] == (3.0 if draw == "times" else 1.0))].reset_index(drop=True)
    x, starts = i1_groups(rows)
    group_of = {float(xk): g for g, (a, b) in enumerate(zip(starts, [*starts[1:], len(rows)])) for xk in x[a:b]}
    for line in ax.lines:
        if line.get_gid() == MAXIMUM or len(line.get_xdata()) < 2:
            continue
        xs, ys = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        for k in range(len(xs) - 1):  # every segment drawn (both ends finite) joins two humans of one group
            if np.isfinite(ys[k]) and np.isfinite(ys[k + 1]) and np.isfinite(xs[k]) and np.isfinite(xs[k + 1]):
                assert group_of[xs[k]] == group_of[xs[k + 1]], (line.get_label(), xs[k], xs[k + 1])
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"{v:g}" for v in sorted(set(rows["I1"].round(6)))]
    assert max(len(label) for label in legend_labels(ax)) <= 70
    renderer = fig.canvas.get_renderer()
    (box,) = [t for t in ax.texts if t.get_gid() == MAXIMUM_BOX]
    extent = box_extent(box, renderer)
    dots = [xy for line in ax.lines for xy in ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()]))
            if np.all(np.isfinite(xy))]
    assert not [xy for xy in dots if extent.x0 <= xy[0] <= extent.x1 and extent.y0 <= xy[1] <= extent.y1]

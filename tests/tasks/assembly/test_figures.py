"""The figures, read as data (matplotlib artists, not pixels): colour bars on the 3-D figures and
on the lines of the 11 I1 values (one distinct colour each), the maximum marked at the point
where the results table has its largest value, every label inside the canvas, and titles that
name the quantity."""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
import pytest

from hrcopt.tasks.assembly.figures import (MAXIMUM, PAPER_FIGURES, QUANTITIES, authors_figures, lines_figure, paper_figure,
                                  scatter_figure)
from hrcopt.tasks.assembly.tables import results_frame
from hrcopt.tasks.assembly.sweep import paper_configurations, run_sweep


@pytest.fixture(scope="module")
def points():
    return run_sweep(paper_configurations(ratios=(5.0,), cubes=(4,)), games=300, seed=3, progress=False).find(4, 5)


def find(fig, gid: str):
    return [a for ax in fig.axes for a in (*ax.lines, *ax.collections, *ax.patches) if a.get_gid() == gid]


def texts_inside_the_canvas(fig) -> list[str]:
    """What reaches outside the figure: an axes with its labels, tick labels and annotations
    (its tight box), the title, a 3-D text at its projected place."""
    from mpl_toolkits.mplot3d import proj3d
    from mpl_toolkits.mplot3d.art3d import Text3D

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    width, height = fig.canvas.get_width_height()
    boxes = [(f"axes {ax.get_title() or ax.get_ylabel()!r}", ax.get_tightbbox(renderer)) for ax in fig.axes]
    if fig._suptitle is not None:
        boxes.append((fig._suptitle.get_text(), fig._suptitle.get_window_extent(renderer)))
    for ax in fig.axes:
        for text in ax.texts:
            if isinstance(text, Text3D):
                x, y, _ = proj3d.proj_transform(*text.get_position_3d(), ax.get_proj())
                moved = ax.text2D(x, y, text.get_text(), transform=ax.transData, fontsize=text.get_fontsize())
                boxes.append((text.get_text(), moved.get_window_extent(renderer)))
                moved.remove()
    outside = [name for name, box in boxes if box.x0 < -1 or box.y0 < -1 or box.x1 > width + 1 or box.y1 > height + 1]
    # an axis label longer than its axes is what runs off the figure with longer numbers or fonts
    for ax in fig.axes:
        if hasattr(ax, "zaxis"):
            continue
        frame = ax.get_window_extent(renderer)
        for label, along in ((ax.yaxis.label, "height"), (ax.xaxis.label, "width")):
            if label.get_text() and getattr(label.get_window_extent(renderer), along) > getattr(frame, along) + 1:
                outside.append(label.get_text())
    return outside


@pytest.mark.parametrize("quantity", list(QUANTITIES))
def test_the_3d_figures_have_a_colour_bar_and_the_maximum_marked(points, quantity):
    fig = scatter_figure(points, quantity, f"{QUANTITIES[quantity].title}\n4 cubes, 1:5")
    dots = fig.axes[0].collections[0]
    assert dots.colorbar is not None and dots.colorbar.ax in fig.axes
    assert dots.colorbar.ax.get_ylabel() == QUANTITIES[quantity].axis_3d.removeprefix("z : ")
    values = np.asarray(dots.get_array())
    assert dots.colorbar.vmin == pytest.approx(values.min()) and dots.colorbar.vmax == pytest.approx(values.max())
    frame = results_frame(points)
    column = {"time_improvement": "time_improvement", "human_error_reduction": "human_error_reduction"}.get(quantity)
    target = (frame[column] if column else frame["c1_mean"] - frame["c3_mean"]).to_numpy()
    best = frame.iloc[int(np.argmax(target))]
    [marker] = find(fig, MAXIMUM)
    xs, ys, zs = marker._offsets3d
    assert (xs[0], ys[0], zs[0]) == pytest.approx((best["I1"], best["I2"], target.max()))
    assert texts_inside_the_canvas(fig) == []


@pytest.mark.parametrize("quantity", list(QUANTITIES))
def test_eleven_i1_lines_have_distinct_colours_a_colour_bar_and_the_maximum(points, quantity):
    title = f"{QUANTITIES[quantity].title}\n4 cubes, 1:5"
    fig = lines_figure(points, quantity, title)
    ax = fig.axes[0]
    lines = [line for line in ax.lines if line.get_label().startswith("I\u2081 = ")]
    assert len(lines) == 11
    colours = {mcolors.to_hex(line.get_color()) for line in lines}
    assert len(colours) == 11  # no colour used twice
    [colorbar_ax] = [a for a in fig.axes if a is not ax]
    assert colorbar_ax.get_ylabel().startswith("I\u2081")
    # sequential: the colour of each line is the colour bar's colour at its I1
    solids = next(c for c in colorbar_ax.collections if c.get_array() is not None)
    for line in lines:
        i1 = float(line.get_label().split("= ")[1])
        assert mcolors.to_hex(solids.to_rgba(i1)) == mcolors.to_hex(line.get_color())
    frame = results_frame(points)
    column = {"time_improvement": "time_improvement", "human_error_reduction": "human_error_reduction"}.get(quantity)
    target = (frame[column] if column else frame["c1_mean"] - frame["c3_mean"]).to_numpy()
    best = frame.iloc[int(np.argmax(target))]
    [marker] = find(fig, MAXIMUM)
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((best["I2"], target.max()))
    assert ax.get_title() == title and QUANTITIES[quantity].title in ax.get_title()
    assert texts_inside_the_canvas(fig) == []  # fig1's y label too


def test_the_papers_figures_mark_their_maximum_and_name_the_quantity(points, tmp_path):
    figure = PAPER_FIGURES[0]  # Figure 7: 4 cubes, 1:5, time improvement
    paths = paper_figure(points, figure, tmp_path, formats=("svg",))
    svg = paths["svg"].read_text()
    assert 'id="maximum' in svg and "Time improvement of C3 over C1 (Eq. 16)" in svg
    best = max(points, key=lambda p: p.time_improvement)
    assert f"maximum {best.time_improvement:.1f} %" in svg


def test_figures_are_written(points, tmp_path):
    out = authors_figures(points, "4 cubes, 1:5", tmp_path, "cubes4_ratio5", formats=("png",))
    assert sorted(out) == [f"fig{k}" for k in range(1, 7)]
    for f in out.values():
        assert f["png"].stat().st_size > 10_000
    fig7 = paper_figure(points, PAPER_FIGURES[0], tmp_path, formats=("png", "svg"))
    svg = fig7["svg"].read_text()
    assert "Values of" in svg or "Values" in svg
    assert fig7["png"].stat().st_size > 10_000


@pytest.mark.parametrize("cubes, ratio, quantity", [(2, 1.0, "human_error_reduction"), (4, 5.0, "time_improvement")])
def test_the_maximums_box_covers_no_point_the_labels_none_another_and_the_exact_value_is_overlaid(cubes, ratio, quantity):
    """Figures 8 and 7 as data, after a draw: the title inside the canvas; the box that labels
    the starred Monte Carlo maximum covers no plotted point and no line label; no two 'I1 = ...'
    labels cover one another (eleven at y = 0 on Figure 8); the exact value at the maximum's
    point is drawn there and written in the box."""
    from hrcopt.tasks.assembly.figures import EXACT, MAXIMUM_BOX, box_extent

    config = paper_configurations(ratios=(ratio,), cubes=(cubes,))
    mc = run_sweep(config, games=300, seed=3, progress=False).find(cubes, ratio)
    exact = run_sweep(config, exact=True, progress=False).find(cubes, ratio)
    fig = lines_figure(mc, quantity, "a title\non two lines", exact=exact)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    canvas = fig.bbox
    title = ax.title.get_window_extent(renderer)
    assert canvas.x0 <= title.x0 and title.x1 <= canvas.x1 and canvas.y0 <= title.y0 and title.y1 <= canvas.y1
    (box,) = [t for t in ax.texts if t.get_gid() == MAXIMUM_BOX]
    frame = box_extent(box, renderer)
    dots = [xy for line in ax.get_lines() for xy in ax.transData.transform(line.get_xydata())]
    assert len(dots) >= 66 and not [xy for xy in dots if frame.x0 <= xy[0] <= frame.x1 and frame.y0 <= xy[1] <= frame.y1]
    labels = [t for t in ax.texts if t.get_text().startswith("I\u2081 = ")]
    extents = [t.get_window_extent(renderer) for t in labels]
    assert len(labels) == 11 and not [k for k, e in enumerate(extents) if frame.overlaps(e)]
    assert not [(a, b) for a in range(11) for b in range(a + 1, 11) if extents[a].overlaps(extents[b])]
    best = max(mc, key=lambda p: getattr(p, quantity))
    there = next(p for p in exact if (p.i1, p.i2) == (best.i1, best.i2))
    (marker,) = find(fig, EXACT)
    assert tuple(marker.get_xydata()[0]) == pytest.approx((best.i2, getattr(there, quantity)))
    assert f"exact there: {getattr(there, quantity):.1f} %" in box.get_text()

"""Figures from simulation results (matplotlib, no pyplot state): the authors' six figures per
configuration and the paper's Figures 7, 8, S2 and S3. Nothing here recomputes a result.

The authors' figures (construction_game.py): for the time difference D_C1 - D_C3, the time
improvement (Eq. 16) and the human-error reduction (Eq. 17), a 2-D figure with one line per I1
against I2 (each line annotated "I1 = ...", coloured by I1 on a sequential colour map with its
colour bar) and a 3-D scatter over (I1, I2) (coloured by the value, with its colour bar). Every
figure marks and labels its maximum, and its title names the quantity. The paper's figures
are the 2-D ones of given configurations, with the paper's axis titles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg", force=False)
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from hrcopt.files import atomic_write  # noqa: E402
from hrcopt.sim.result import PointResult  # noqa: E402

__all__ = ["PUZZLE_AXES", "QUANTITIES", "PAPER_FIGURES", "PaperFigure", "best_point", "lines_figure", "scatter_figure", "write_figure",
           "authors_figures", "paper_figure", "place_clear_of_points", "box_extent"]

FORMATS = ("png", "svg")


@dataclass(frozen=True)
class Quantity:
    """A quantity of the results: its field, what the figures call it, and its unit."""

    key: str
    title: str
    axis_2d: str
    axis_3d: str
    unit: str

    def value(self, p: PointResult) -> float:
        return float(getattr(p, self.key))

    def shown(self, value: float) -> str:
        return f"{value:.1f} {self.unit}" if self.unit == "s" else f"{value:.1f} %"


def _simulations(games: int | None) -> str:
    return "the exact evaluation" if games is None else f"{games} simulations"


QUANTITIES = {
    "time_difference": Quantity(
        "time_difference", "Time saved by C3: mean time with C1 - mean time with C3",
        "Difference between the average output time (seconds)\nobtained by case 1 and 3 over {n}",
        "z : mean time with C1 - mean time with C3 (s)", "s",
    ),
    "time_improvement": Quantity("time_improvement", "Time improvement of C3 over C1 (Eq. 16)",
                                 "Percentage of the time improvement", "z : Percentage of the time improvement", "%"),
    "human_error_reduction": Quantity("human_error_reduction", "Human-error reduction of C3 (Eq. 17)",
                                      "Percentage of human errors reduction\nobtained over {n}",
                                      "z : Percentage of reduction of human errors", "%"),
}

#: the sequential colour map of I1 (0 ... 1): one colour per line, read off the colour bar
I1_COLOURS = "viridis"
#: the gid of the artist that marks a figure's maximum (for the tests, and for anyone editing the SVG)
MAXIMUM = "maximum"


def _by_i1(points: Sequence[PointResult]) -> dict[float, list[PointResult]]:
    lines: dict[float, list[PointResult]] = {}
    for p in points:
        lines.setdefault(round(p.i1, 6), []).append(p)
    return {k: sorted(v, key=lambda q: q.i2) for k, v in sorted(lines.items())}


def best_point(points: Sequence[PointResult], quantity: str) -> PointResult:
    """The point where ``quantity`` is largest (the first one on a tie, in grid order)."""
    q = QUANTITIES[quantity]
    return max(points, key=q.value)


#: the names of a point's coordinates: the probabilities of the human's g, w and b (Sec. 5.4.1)
PUZZLE_AXES = ("I\u2081", "I\u2082", "I\u2083")


def _where(p: PointResult, names: Sequence[str] = PUZZLE_AXES) -> str:
    return f"{names[0]} = {p.i1:g}, {names[1]} = {p.i2:g}, {names[2]} = {p.i3:.1f}"


def lines_figure(points: Sequence[PointResult], quantity: str, title: str, ylabel: str | None = None,
                 exact: Sequence[PointResult] | None = None, names: Sequence[str] = PUZZLE_AXES,
                 colour_label: str = "I\u2081 of the line (P(human good action))") -> Figure:
    """One line per I1 value (x: I2), coloured by I1 on a sequential colour map with its colour
    bar, each annotated 'I1 = ...' just below its last dot (no two labels on one another); the
    maximum is marked with a star and labelled in a box that covers no plotted point. Given
    the ``exact`` evaluation of the same grid, a Monte Carlo maximum (a maximum over noisy
    estimates, biased upwards) gets the exact value at its point beside it, drawn and written.
    ``names``: what I1, I2 and I3 are called (another task's human: P(its actions))."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    q = QUANTITIES[quantity]
    games = points[0].games if points else None
    # a fixed layout (margins for two-line titles and axis labels, the colour bar in its own
    # axes): the constrained layout cost half of every draw, and the figures all share one shape
    fig = Figure(figsize=(12, 7), dpi=100)
    fig.subplots_adjust(left=0.085, right=0.895, bottom=0.08, top=0.88)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.grid(True)
    norm, cmap = Normalize(0.0, 1.0), colormaps[I1_COLOURS]
    labels = []
    for i1, line in _by_i1(points).items():
        xs = [p.i2 for p in line]
        ys = [q.value(p) for p in line]
        ax.plot(xs, ys, "-o", markersize=4, color=cmap(norm(i1)), label=f"{names[0]} = {i1:g}")
        labels.append(ax.annotate(f"{names[0]} = {i1:g}", xy=(xs[-1], ys[-1]), xytext=(3, -5), textcoords="offset points",
                                  fontsize=8, ha="left", va="top", color="0.2"))
    ax.set_xlim(-0.03, 1.18)
    low, high = ax.get_ylim()
    ax.set_ylim(low - 0.06 * (high - low), high + 0.04 * (high - low))  # room for the labels under the lowest dots
    if points:
        best = best_point(points, quantity)
        y = q.value(best)
        ax.plot([best.i2], [y], "*", color="#d62728", markeredgecolor="k", markersize=16, zorder=5, gid=MAXIMUM,
                label="maximum")
        text = f"maximum {q.shown(y)}" + ("" if games is None else f" ({games} games)") + f"\n{_where(best, names)}"
        there = {(round(p.i1, 6), round(p.i2, 6)): p for p in exact or ()}.get((round(best.i1, 6), round(best.i2, 6)))
        if there is not None and games is not None:
            ax.plot([best.i2], [q.value(there)], "D", mfc="none", mec="k", mew=1.2, markersize=9, zorder=6, gid=EXACT,
                    label="exact value there")
            text += f"\nexact there: {q.shown(q.value(there))} (\u25c7)"
        box = ax.annotate(text, xy=(best.i2, y), xytext=(0.5, 0.5), textcoords="axes fraction", ha="left", va="top",
                          fontsize=10, arrowprops=dict(arrowstyle="->", shrinkB=9), bbox=dict(boxstyle="round", fc="white", ec="0.6"),
                          zorder=7, gid=MAXIMUM_BOX)
        _spread(fig, labels)
        place_clear_of_points(fig, ax, box, labels)
    else:
        _spread(fig, labels)
    colorbar = fig.colorbar(ScalarMappable(norm, cmap), cax=fig.add_axes((0.905, 0.08, 0.015, 0.80)))
    colorbar.set_label(colour_label)
    ax.set_xlabel(f"Values of {names[1]}")
    ax.set_ylabel((ylabel or q.axis_2d).format(n=_simulations(games)), fontsize=9)
    ax.set_title(title)
    return fig


#: the gid of the exact value drawn at a Monte Carlo maximum, and of the maximum's box
EXACT = "exact_at_maximum"
MAXIMUM_BOX = "maximum_box"


def _points_in_display(ax) -> list[tuple[float, float]]:  # noqa: ANN001 - a matplotlib Axes
    return [tuple(xy) for line in ax.get_lines() for xy in ax.transData.transform(line.get_xydata())]


def place_clear_of_points(fig: Figure, ax, box, labels: Sequence = ()) -> None:  # noqa: ANN001 - matplotlib Axes and Annotation
    """Move the annotation ``box`` (axes-fraction position, top-left anchor) to the place of a
    grid over the axes where its box covers no plotted point (6 px around each, for the
    markers) and no label of ``labels``, nearest the marked point."""
    renderer = fig.canvas.get_renderer()
    dots = _points_in_display(ax)
    taken = [label.get_window_extent(renderer) for label in labels]
    target = ax.transData.transform(box.xy)
    frame = ax.get_window_extent(renderer)
    best, best_distance = None, float("inf")
    for top in (0.97, 0.85, 0.73, 0.61, 0.49, 0.37, 0.25):
        for left in (0.02, 0.14, 0.26, 0.38, 0.5, 0.62, 0.74):
            box.set_position((left, top))
            extent = box_extent(box, renderer).padded(6)
            if extent.x1 > frame.x1 or extent.y0 < frame.y0:
                continue
            if any(extent.x0 <= x <= extent.x1 and extent.y0 <= y <= extent.y1 for x, y in dots) or \
                    any(extent.overlaps(other) for other in taken):
                continue
            distance = (extent.x0 - target[0]) ** 2 + (extent.y1 - target[1]) ** 2
            if distance < best_distance:
                best, best_distance = (left, top), distance
    if best is not None:
        box.set_position(best)


def box_extent(box, renderer):  # noqa: ANN001, ANN201 - a matplotlib Annotation, its renderer -> Bbox
    """The display extent of an annotation's text box (its rounded frame; not its arrow)."""
    from matplotlib.text import Text

    box.update_positions(renderer)
    patch = box.get_bbox_patch()
    if patch is None:
        return Text.get_window_extent(box, renderer)
    box.update_bbox_position_size(renderer)
    return patch.get_window_extent(renderer)


def _spread(fig: Figure, labels: list) -> None:
    """Move the line labels down, one step of their height at a time, until none covers another."""
    renderer = fig.canvas.get_renderer()
    placed = []
    for label in sorted(labels, key=lambda a: (a.xy[0], a.xy[1])):
        offset = label.xyann
        for _ in range(20):
            extent = label.get_window_extent(renderer)
            if not any(extent.overlaps(other) for other in placed):
                break
            offset = (offset[0], offset[1] - 9)
            label.xyann = offset
        placed.append(label.get_window_extent(renderer))


def scatter_figure(points: Sequence[PointResult], quantity: str, title: str) -> Figure:
    """The 3-D scatter over (I1, I2), coloured by the value, with its colour bar; the maximum
    is marked and labelled."""
    q = QUANTITIES[quantity]
    fig = Figure(figsize=(10, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    z = [q.value(p) for p in points]
    dots = ax.scatter([p.i1 for p in points], [p.i2 for p in points], z, c=z, cmap="viridis", depthshade=False)
    if points:
        best = best_point(points, quantity)
        y = q.value(best)
        ax.scatter([best.i1], [best.i2], [y], marker="*", s=320, c="#d62728", edgecolors="k", depthshade=False, gid=MAXIMUM,
                   zorder=5)
        ax.text2D(0.02, 0.96, f"\u2605 maximum {q.shown(y)}\n   {_where(best)}", transform=ax.transAxes, fontsize=9,
                  va="top", bbox={"boxstyle": "round", "fc": "white", "ec": "0.6"})  # beside the plot: never under a dot
    colorbar = fig.colorbar(dots, ax=ax, shrink=0.7, pad=0.12)
    colorbar.set_label(q.axis_3d.removeprefix("z : "))
    ax.set_xlabel("x : I\u2081", labelpad=10)
    ax.set_ylabel("y : I\u2082", labelpad=10)
    ax.set_zlabel(q.axis_3d, labelpad=10)
    fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.0, right=0.95, top=0.9, bottom=0.03)
    return fig


def write_figure(fig: Figure, folder: Path, stem: str, formats: Sequence[str] = FORMATS) -> dict[str, Path]:
    """Save as PNG and SVG (each through a temporary file, then renamed)."""
    out = {}
    for fmt in formats:
        out[fmt] = atomic_write(Path(folder) / f"{stem}.{fmt}", lambda p, f=fmt: fig.savefig(p, format=f))
    return out


def authors_figures(points: Sequence[PointResult], label: str, folder: Path, stem: str,
                    formats: Sequence[str] = FORMATS, exact: Sequence[PointResult] | None = None) -> dict[str, dict[str, Path]]:
    """The authors' six figures of one configuration: fig1/fig2 time difference (2-D, 3-D),
    fig3/fig4 time improvement, fig5/fig6 human-error reduction (the 2-D ones with the
    ``exact`` value at a Monte Carlo maximum, when given)."""
    out = {}
    games = points[0].games if points else None
    for k, quantity in enumerate(("time_difference", "time_improvement", "human_error_reduction")):
        title = f"{QUANTITIES[quantity].title}\n{label} ({_simulations(games)})"
        out[f"fig{2 * k + 1}"] = write_figure(lines_figure(points, quantity, title, exact=exact), folder, f"{stem}_fig{2 * k + 1}",
                                              formats)
        out[f"fig{2 * k + 2}"] = write_figure(scatter_figure(points, quantity, title), folder, f"{stem}_fig{2 * k + 2}", formats)
    return out


@dataclass(frozen=True)
class PaperFigure:
    """A figure of the paper: which configuration and which quantity, and its caption."""

    name: str
    cubes: int
    ratio: float
    quantity: str
    ylabel: str
    caption: str
    paper_max: float


PAPER_FIGURES = (
    PaperFigure("Figure 7", 4, 5.0, "time_improvement", "Percentage of the time improvement",
                "Percentage of time improvement between C3 and C1 for a 4-cube puzzle, t_h = {15, 0, 15}, "
                "t_r = {75, 0, 75} (ratio 1/5)", 66.7),
    PaperFigure("Figure 8", 2, 1.0, "human_error_reduction", "Percentage of human errors reduction",
                "Percentage of human errors reduction between the predicted probability of human errors and the "
                "measured one for a 2-cube puzzle, t_h = t_r = {15, 0, 15} (ratio 1/1)", 50.6),
    PaperFigure("Figure S2", 3, 3.0, "time_improvement", "Percentage of the time improvement",
                "Percentage of time improvement between C3 and C1 for a 3-cube puzzle, t_h = {15, 0, 15}, "
                "t_r = {45, 0, 45} (ratio 1/3)", 40.0),
    PaperFigure("Figure S3", 3, 3.0, "human_error_reduction", "Percentage of human errors reduction",
                "Percentage of human errors reduction between the predicted probability of human errors and the "
                "measured one for a 3-cube puzzle, t_h = {15, 0, 15}, t_r = {45, 0, 45} (ratio 1/3)", 27.9),
)


def paper_figure(points: Sequence[PointResult], figure: PaperFigure, folder: Path,
                 formats: Sequence[str] = FORMATS, exact: Sequence[PointResult] | None = None) -> dict[str, Path]:
    """One of the paper's figures, its maximum marked with I1, I2, I3 as the paper's Figure 7
    does (and the ``exact`` value there, when given)."""
    games = points[0].games
    title = (f"{figure.name}: {QUANTITIES[figure.quantity].title}\n{figure.cubes}-cube puzzle, "
             f"t_h/t_r = 1/{figure.ratio:g} ({_simulations(games)})")
    fig = lines_figure(points, figure.quantity, title, ylabel=figure.ylabel, exact=exact)
    stem = figure.name.lower().replace(" ", "_")
    return write_figure(fig, folder, stem, formats)

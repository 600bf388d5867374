"""Figures from simulation results (matplotlib, no pyplot state): the authors' six figures per
configuration and the paper's Figures 7, 8, S2 and S3. Nothing here recomputes a result.

The authors' figures (construction_game.py): for the time difference D_C1 - D_C3, the time
improvement (Eq. 16) and the human-error reduction (Eq. 17), a 2-D figure with one line per I1
against I2 (each line annotated "I1 = ...") and a 3-D scatter over (I1, I2). The paper's
figures are the 2-D ones of given configurations, with the paper's axis titles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg", force=False)
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from hrcopt.report.tables import atomic_write  # noqa: E402
from hrcopt.sim.result import PointResult  # noqa: E402

__all__ = ["QUANTITIES", "PAPER_FIGURES", "PaperFigure", "lines_figure", "scatter_figure", "write_figure",
           "authors_figures", "paper_figure"]

FORMATS = ("png", "svg")


@dataclass(frozen=True)
class Quantity:
    key: str
    axis_2d: str
    axis_3d: str

    def value(self, p: PointResult) -> float:
        return float(getattr(p, self.key))


def _simulations(games: int | None) -> str:
    return "the exact evaluation" if games is None else f"{games} simulations"


QUANTITIES = {
    "time_difference": Quantity(
        "time_difference",
        "Difference between the average output time (seconds) obtained by case 1 and 3 over {n}",
        "z : mean time with C1 - mean time with C3 (seconds)",
    ),
    "time_improvement": Quantity("time_improvement", "Percentage of the time improvement",
                                 "z : Percentage of the time improvement"),
    "human_error_reduction": Quantity("human_error_reduction",
                                      "Percentage of human errors reduction obtained over {n}",
                                      "z : Percentage of reduction of human errors"),
}


def _by_i1(points: Sequence[PointResult]) -> dict[float, list[PointResult]]:
    lines: dict[float, list[PointResult]] = {}
    for p in points:
        lines.setdefault(round(p.i1, 6), []).append(p)
    return {k: sorted(v, key=lambda q: q.i2) for k, v in sorted(lines.items())}


def lines_figure(points: Sequence[PointResult], quantity: str, title: str, ylabel: str | None = None,
                 mark: PointResult | None = None) -> Figure:
    """One line per I1 value (x: I2), each annotated 'I1 = ...' at its last dot, and a legend."""
    q = QUANTITIES[quantity]
    games = points[0].games if points else None
    fig = Figure(figsize=(12, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.grid(True)
    for i1, line in _by_i1(points).items():
        xs = [p.i2 for p in line]
        ys = [q.value(p) for p in line]
        ax.plot(xs, ys, "-o", markersize=4, label=f"I\u2081 = {i1:g}")
        ax.annotate(f"I\u2081 = {i1:g}", xy=(xs[-1], ys[-1]), xytext=(xs[-1] + 0.04, ys[-1]), fontsize=8,
                    arrowprops=dict(arrowstyle="-", lw=0.5))
    if mark is not None:
        y = q.value(mark)
        ax.plot([mark.i2], [y], "k*", markersize=14, zorder=5)
        ax.annotate(f"I\u2081 = {mark.i1:g}, I\u2082 = {mark.i2:g}, I\u2083 = {mark.i3:.1f}\n{y:.1f} %",
                    xy=(mark.i2, y), xytext=(mark.i2 + 0.12, y * 0.93 if y else 1.0),
                    arrowprops=dict(arrowstyle="->"), fontsize=10)
    ax.set_xlabel("Values of I\u2082")
    ax.set_ylabel((ylabel or q.axis_2d).format(n=_simulations(games)), fontsize=9)
    ax.set_xlim(-0.03, 1.18)
    ax.set_title(title)
    ax.legend(title="each line: one I\u2081", fontsize=8, ncol=2, loc="upper right")
    fig.subplots_adjust(left=0.08, right=0.98, top=0.94, bottom=0.08)
    return fig


def scatter_figure(points: Sequence[PointResult], quantity: str, title: str) -> Figure:
    """The 3-D scatter over (I1, I2), coloured by the value."""
    q = QUANTITIES[quantity]
    fig = Figure(figsize=(10, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    z = [q.value(p) for p in points]
    ax.scatter([p.i1 for p in points], [p.i2 for p in points], z, c=z, cmap="viridis")
    ax.set_xlabel("x : I\u2081", labelpad=10)
    ax.set_ylabel("y : I\u2082", labelpad=10)
    ax.set_zlabel(q.axis_3d, labelpad=10)
    ax.set_title(title)
    fig.subplots_adjust(left=0.0, right=0.92, top=0.95, bottom=0.03)
    return fig


def write_figure(fig: Figure, folder: Path, stem: str, formats: Sequence[str] = FORMATS) -> dict[str, Path]:
    """Save as PNG and SVG (each through a temporary file, then renamed)."""
    out = {}
    for fmt in formats:
        out[fmt] = atomic_write(Path(folder) / f"{stem}.{fmt}", lambda p, f=fmt: fig.savefig(p, format=f))
    return out


def authors_figures(points: Sequence[PointResult], label: str, folder: Path, stem: str,
                    formats: Sequence[str] = FORMATS) -> dict[str, dict[str, Path]]:
    """The authors' six figures of one configuration: fig1/fig2 time difference (2-D, 3-D),
    fig3/fig4 time improvement, fig5/fig6 human-error reduction."""
    out = {}
    for k, quantity in enumerate(("time_difference", "time_improvement", "human_error_reduction")):
        out[f"fig{2 * k + 1}"] = write_figure(lines_figure(points, quantity, label), folder, f"{stem}_fig{2 * k + 1}", formats)
        out[f"fig{2 * k + 2}"] = write_figure(scatter_figure(points, quantity, label), folder, f"{stem}_fig{2 * k + 2}", formats)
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
                 formats: Sequence[str] = FORMATS) -> dict[str, Path]:
    """One of the paper's figures; Figure 7 marks its best dot with I1, I2, I3 as the paper does."""
    q = QUANTITIES[figure.quantity]
    best = max(points, key=q.value)
    games = points[0].games
    title = f"{figure.name}: {figure.cubes}-cube puzzle, t_h/t_r = 1/{figure.ratio:g} ({_simulations(games)})"
    fig = lines_figure(points, figure.quantity, title, ylabel=figure.ylabel, mark=best if figure.name == "Figure 7" else None)
    stem = figure.name.lower().replace(" ", "_")
    return write_figure(fig, folder, stem, formats)

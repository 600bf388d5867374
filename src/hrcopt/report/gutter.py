"""Figures of the gutter-and-ball task (Sec. 3): the robot's learning curve, and the learned
behaviour under two metric sets (ball position and the angle the human holds over time).
They draw result data (:class:`~hrcopt.tasks.gutter.LearningCurve`, episode trajectories);
nothing here trains or simulates."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hrcopt.files import atomic_write

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


#: the gid of the artists that mark a figure's maximum (as in :mod:`hrcopt.tasks.assembly.figures`)
MAXIMUM = "maximum"


def _figure(**kwargs):  # noqa: ANN003, ANN202 - a matplotlib Figure, no pyplot state
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, stem: Path, formats: Sequence[str]) -> list[Path]:  # noqa: ANN001
    return [atomic_write(stem.with_suffix(f".{fmt}"), lambda p, f=fmt: fig.savefig(p, format=f, dpi=120, bbox_inches="tight"))
            for fmt in formats]


def _mark(ax, x: float, y: float, text: str, colour: str = "#d62728") -> None:  # noqa: ANN001
    ax.plot([x], [y], "*", color=colour, markeredgecolor="k", markersize=13, zorder=6, gid=MAXIMUM)
    ax.annotate(text, xy=(x, y), xytext=(8, -12), textcoords="offset points", fontsize=8, va="top",
                bbox=dict(boxstyle="round", fc="white", ec="0.6"), zorder=7)


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (the first points average what there is)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    n = np.arange(1, values.size + 1)
    lo = np.maximum(0, n - window)
    return (c[n] - c[lo]) / (n - lo)


def learning_curve_plot(curve, title: str = ""):  # noqa: ANN001, ANN201 - a LearningCurve; a Figure
    """The learning curve: for Q-learning the return of each episode and its moving average;
    for value iteration the expected return of the greedy policy after sweep k, and the
    Bellman residual max |V_{k+1} - V_k| (log scale). The best return is marked."""
    if curve.unit == "episode":
        fig = _figure(figsize=(7, 4))
        ax = fig.add_subplot()
        episodes = np.arange(1, curve.returns.size + 1)
        window = max(1, curve.returns.size // 50)
        mean = moving_average(curve.returns, window)
        ax.plot(episodes, curve.returns, color="0.8", lw=0.6, label="return of the episode")
        ax.plot(episodes, mean, color="tab:blue", lw=1.8, label=f"moving mean ({window} episodes)")
        best = int(np.nanargmax(mean))
        _mark(ax, episodes[best], mean[best], f"best moving mean {mean[best]:.2f} (episode {episodes[best]})")
        ax.set_xlabel("training episode")
        ax.set_ylabel("return (sum of rewards)")
        low = np.nanpercentile(curve.returns, 2)
        ax.set_ylim(min(low, np.nanmin(moving_average(curve.returns, window))) * 1.05, 0.5)
        ax.legend(loc="lower right")
    else:
        fig = _figure(figsize=(10, 4))
        ax, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
        ax.plot(curve.steps, curve.returns, "o-", color="tab:blue")
        best = int(np.nanargmax(curve.returns))
        _mark(ax, curve.steps[best], curve.returns[best], f"best {curve.returns[best]:.2f} (sweep {curve.steps[best]})")
        ax.set_xscale("log")
        ax.set_xlabel("value-iteration sweep k")
        ax.set_ylabel("expected return of the greedy policy")
        ax2.semilogy(np.arange(1, curve.residual.size + 1), np.maximum(curve.residual, 1e-16), color="tab:red")
        ax2.set_xlabel("value-iteration sweep k")
        ax2.set_ylabel("Bellman residual max |V_{k+1} - V_k|")
        ax2.grid(True, which="both", alpha=0.3)
    ax.grid(True, alpha=0.3)
    fig.suptitle(title or "Learning curve")
    return fig


def learning_curve_figure(curve, stem: str | Path, title: str = "", formats: Sequence[str] = ("png", "svg")) -> list[Path]:  # noqa: ANN001
    """Write :func:`learning_curve_plot` in each format."""
    return _save(learning_curve_plot(curve, title), Path(stem), formats)


def behaviour_plot(runs: Mapping[str, Any], comfort: float = 20.0, limit: float = 30.0,
                   title: str = ""):  # noqa: ANN201 - a matplotlib Figure
    """The learned behaviour under each metric set (one :class:`~hrcopt.tasks.gutter.Episode` each, keyed by the metric set's
    name): the ball's position relative to the centre C_g over time, the robot's angle, and
    the angle the human holds, with the comfort range [-comfort, comfort] shaded and the
    constraint +-limit dashed. Angles are held over each step (t_k, t_k+1]. The largest angle
    the human holds under each metric set is marked: what changing the metric set changes."""
    fig = _figure(figsize=(8, 8.5))
    top = fig.add_subplot(3, 1, 1)
    middle = fig.add_subplot(3, 1, 2, sharex=top)
    bottom = fig.add_subplot(3, 1, 3, sharex=top)
    for k, (name, run) in enumerate(runs.items()):
        colour = COLOURS[k % len(COLOURS)]
        top.plot(run.time, run.ball_position, "-o", ms=3, color=colour, label=name)
        middle.stairs(run.robot_angle, run.time, baseline=None, color=colour, lw=1.6, label=name)
        bottom.stairs(run.human_posture, run.time, baseline=None, color=colour, lw=1.6, label=name)
        posture = np.asarray(run.human_posture, dtype=float)
        if posture.size:
            j = int(np.argmax(np.abs(posture)))
            t = np.asarray(run.time, dtype=float)
            _mark(bottom, (t[j] + t[j + 1]) / 2, posture[j], f"{name}: largest {abs(posture[j]):.1f}°", colour)
    top.axhline(0.0, color="k", lw=0.8)
    top.set_ylabel("ball position C_b - C_g (m)")
    top.legend(title="metric set", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    top.grid(True, alpha=0.3)
    middle.set_ylabel("robot's angle (°)")
    middle.grid(True, alpha=0.3)
    bottom.axhspan(-comfort, comfort, color="tab:green", alpha=0.12, label=f"comfort [-{comfort:g}°, {comfort:g}°]")
    for axis in (middle, bottom):
        for sign in (-1, 1):
            axis.axhline(sign * limit, color="tab:red", ls="--", lw=0.8)
    bottom.set_ylabel("angle the human holds (°)")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    bottom.grid(True, alpha=0.3)
    fig.suptitle(title or "Learned behaviour under two metric sets")
    return fig


def behaviour_figure(runs: Mapping[str, Mapping[str, np.ndarray]], stem: str | Path, comfort: float = 20.0,
                     limit: float = 30.0, title: str = "", formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Write :func:`behaviour_plot` in each format."""
    return _save(behaviour_plot(runs, comfort, limit, title), Path(stem), formats)

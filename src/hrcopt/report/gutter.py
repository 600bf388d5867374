"""Figures of the gutter-and-ball task (Sec. 3): the robot's learning curve, and the learned
behaviour under two metric sets (ball position and the angle the human holds over time).
They draw result data (:class:`~hrcopt.tasks.gutter.LearningCurve`,
:class:`~hrcopt.tasks.gutter.Episode`); nothing here trains or simulates."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hrcopt.tasks.gutter import Episode, LearningCurve

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, stem: Path, formats: Sequence[str]) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        fig.savefig(path, dpi=120, bbox_inches="tight")
        paths.append(path)
    return paths


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (the first points average what there is)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    n = np.arange(1, values.size + 1)
    lo = np.maximum(0, n - window)
    return (c[n] - c[lo]) / (n - lo)


def learning_curve_figure(curve: LearningCurve, stem: str | Path, title: str = "", formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """The learning curve: for Q-learning the return of each episode and its moving average;
    for value iteration the expected return of the greedy policy after sweep k, and the
    Bellman residual max |V_{k+1} - V_k| (log scale)."""
    plt = _pyplot()
    if curve.unit == "episode":
        fig, ax = plt.subplots(figsize=(7, 4))
        episodes = np.arange(1, curve.returns.size + 1)
        window = max(1, curve.returns.size // 50)
        ax.plot(episodes, curve.returns, color="0.8", lw=0.6, label="return of the episode")
        ax.plot(episodes, moving_average(curve.returns, window), color="tab:blue", lw=1.8, label=f"moving mean ({window} episodes)")
        ax.set_xlabel("training episode")
        ax.set_ylabel("return (sum of rewards)")
        low = np.nanpercentile(curve.returns, 2)
        ax.set_ylim(min(low, np.nanmin(moving_average(curve.returns, window))) * 1.05, 0.5)
        ax.legend(loc="lower right")
    else:
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4))
        ax.plot(curve.steps, curve.returns, "o-", color="tab:blue")
        ax.set_xscale("log")
        ax.set_xlabel("value-iteration sweep k")
        ax.set_ylabel("expected return of the greedy policy")
        ax2.semilogy(np.arange(1, curve.residual.size + 1), np.maximum(curve.residual, 1e-16), color="tab:red")
        ax2.set_xlabel("value-iteration sweep k")
        ax2.set_ylabel("Bellman residual max |V_{k+1} - V_k|")
        ax2.grid(True, which="both", alpha=0.3)
    ax.grid(True, alpha=0.3)
    fig.suptitle(title or "Learning curve")
    paths = _save(fig, Path(stem), formats)
    plt.close(fig)
    return paths


def behaviour_figure(runs: Mapping[str, Episode], stem: str | Path, comfort: float = 20.0,
                     limit: float = 30.0, title: str = "", formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """The learned behaviour under each metric set (one episode each, keyed by the metric set's
    name): the ball's position relative to the centre C_g over time, the robot's angle, and
    the angle the human holds, with the comfort range [-comfort, comfort] shaded and the
    constraint +-limit dashed. Angles are held over each step (t_k, t_k+1]."""
    plt = _pyplot()
    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    for k, (name, run) in enumerate(runs.items()):
        colour = COLOURS[k % len(COLOURS)]
        top.plot(run.time, run.ball_position, "-o", ms=3, color=colour, label=name)
        middle.stairs(run.robot_angle, run.time, baseline=None, color=colour, lw=1.6, label=name)
        bottom.stairs(run.human_posture, run.time, baseline=None, color=colour, lw=1.6, label=name)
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
    paths = _save(fig, Path(stem), formats)
    plt.close(fig)
    return paths

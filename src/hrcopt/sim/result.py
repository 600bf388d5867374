"""One point of a simulation (a human model in a configuration): the published columns.

Eq. 16: time improvement = (D_C1 - D_C3) / D_C1 * 100, with D the mean total times.
Eq. 17: human-error reduction = (I3 - mean(N_he / N_ha)) / I3 * 100, the mean taken over the
C3 games; 0 where I3 = 0 (I3 compared after rounding to 2 decimals, as the authors' code does).

A Monte Carlo figure is an :class:`Estimate`: the mean over the games, its standard error and
the 95 % interval of the normal approximation (:func:`estimate`); Eq. 16 over paired games gets
its standard error by the delta method on the pairs (:func:`time_improvement_estimate`); the
mean of independent points' figures gets sqrt(sum se_i^2) / n (:func:`mean_estimate`). Every
command writes them the same way: :meth:`Estimate.columns` in a table, :func:`uncertainty` in a
JSON document.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["Estimate", "PointResult", "ROW_FIELDS", "Z_95", "estimate", "human_error_reduction",
           "human_error_reduction_estimate", "mean_estimate", "point_estimates", "time_improvement", "time_improvement_estimate",
           "uncertainty"]

#: The two-sided 95 % quantile of the standard normal distribution.
Z_95 = 1.959963984540054

ROW_FIELDS = (
    "I1", "I2", "c3_mean", "c1_mean", "c3_std", "c1_std", "c3_min", "c3_max", "c1_min", "c1_max",
    "time_improvement", "human_error_reduction",
)


def time_improvement(c1_mean: float, c3_mean: float) -> float:
    """Eq. 16, in percent."""
    return (c1_mean - c3_mean) / c1_mean * 100.0


def human_error_reduction(i3: float, error_ratio: float) -> float:
    """Eq. 17, in percent: ``error_ratio`` is the mean over games of errors/actions."""
    if round(i3, 2) == 0:
        return 0.0
    return (i3 - error_ratio) / i3 * 100.0


@dataclass(frozen=True)
class Estimate:
    """A Monte Carlo figure: its ``mean`` over the games and the ``standard_error`` of that mean;
    the 95 % interval is mean +/- 1.96 standard errors (normal approximation, games >> 1)."""

    mean: float
    standard_error: float

    @property
    def interval_95(self) -> tuple[float, float]:
        half = Z_95 * self.standard_error
        return (self.mean - half, self.mean + half)

    def document(self) -> dict[str, Any]:
        return {"mean": self.mean, "standard_error": self.standard_error, "interval_95": list(self.interval_95)}

    def columns(self, name: str) -> dict[str, float]:
        """The figure as the columns of a table: ``name`` (the mean), ``name_se``,
        ``name_ci_low`` and ``name_ci_high`` (the 95 % interval)."""
        low, high = self.interval_95
        return {name: self.mean, f"{name}_se": self.standard_error, f"{name}_ci_low": low, f"{name}_ci_high": high}

    def scaled(self, factor: float) -> Estimate:
        """``factor`` times the figure (a known constant: the standard error scales with it)."""
        return Estimate(factor * self.mean, abs(factor) * self.standard_error)


def estimate(samples: Any) -> Estimate:
    """The mean of per-game values and its standard error s / sqrt(n) (s the sample std,
    ddof = 1; 0 for one game)."""
    x = np.asarray(samples, dtype=float)
    se = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
    return Estimate(float(x.mean()), se)


def mean_estimate(estimates: Sequence[Estimate]) -> Estimate:
    """The mean of independent Monte Carlo figures (points seeded apart, as a grid's are) and
    its standard error sqrt(sum se_i^2) / n."""
    se = np.array([e.standard_error for e in estimates], dtype=float)
    return Estimate(float(np.mean([e.mean for e in estimates])), float(math.sqrt(float(np.sum(se * se))) / se.size))


def uncertainty(figures: dict[str, Estimate]) -> dict[str, dict[str, Any]]:
    """The standard error and the 95 % interval of each Monte Carlo figure, by name: the
    ``standard_error`` and ``interval_95`` of a JSON document beside the figures' means."""
    return {"standard_error": {k: e.standard_error for k, e in figures.items()},
            "interval_95": {k: list(e.interval_95) for k, e in figures.items()}}


def time_improvement_estimate(robot: Any, baseline: Any) -> Estimate:
    """Eq. 16 of paired games, 100 (1 - a / b) with a, b the mean total times of the robot's and
    the baseline's games (game k of both faced the same human draws), and its standard error by
    the delta method on the pairs: Var(a / b) ~ (Var x - 2 r Cov(x, y) + r^2 Var y) / (n b^2),
    r = a / b."""
    x, y = np.asarray(robot, dtype=float), np.asarray(baseline, dtype=float)
    a, b = float(x.mean()), float(y.mean())
    n = x.size
    if n < 2:
        return Estimate(time_improvement(b, a), 0.0)
    cov = np.cov(x, y, ddof=1)
    r = a / b
    var = (cov[0, 0] - 2.0 * r * cov[0, 1] + r * r * cov[1, 1]) / (n * b * b)
    return Estimate(time_improvement(b, a), 100.0 * math.sqrt(max(float(var), 0.0)))


def human_error_reduction_estimate(i3: float, ratios: Any) -> Estimate:
    """Eq. 17 of the per-game error ratios N_he / N_ha of the robot's games: (I3 - mean) / I3 x
    100, whose standard error is 100 / I3 times the mean's; 0 where I3 = 0."""
    ratio = estimate(ratios)
    if round(i3, 2) == 0:
        return Estimate(0.0, 0.0)
    return Estimate(human_error_reduction(i3, ratio.mean), 100.0 * ratio.standard_error / i3)


def point_estimates(c3: Any, c1: Any, ratios: Any, i3: float) -> dict[str, Estimate]:
    """The Monte Carlo figures of a point of the puzzle's sweep with their standard errors, from
    the paired games' times of C3 and of C1 and C3's error ratios: the mean times
    (:func:`estimate`), Eq. 16 of the pairs (:func:`time_improvement_estimate`) and Eq. 17
    (:func:`human_error_reduction_estimate`), as the scenario path computes them."""
    return {"c3_mean": estimate(c3), "c1_mean": estimate(c1), "time_improvement": time_improvement_estimate(c3, c1),
            "human_error_reduction": human_error_reduction_estimate(i3, ratios)}


@dataclass(frozen=True)
class PointResult:
    """The results of one (I1, I2) point. ``games`` is None for an exact evaluation, where the
    minima and maxima are None as well. ``error_ratio`` is mean(N_he/N_ha) over the C3 games.
    ``estimates``, when the Monte Carlo was asked for them, are the point's figures with their
    standard errors (c3_mean, c1_mean, time_improvement, human_error_reduction: :class:`Estimate`)."""

    i1: float
    i2: float
    games: int | None
    c3_mean: float
    c1_mean: float
    c3_std: float
    c1_std: float
    c3_min: float | None
    c3_max: float | None
    c1_min: float | None
    c1_max: float | None
    time_improvement: float
    human_error_reduction: float
    error_ratio: float
    estimates: dict[str, Estimate] | None = None

    @property
    def i3(self) -> float:
        return max(0.0, 1.0 - (self.i1 + self.i2))

    @property
    def time_difference(self) -> float:
        """D_C1 - D_C3 in seconds (the authors' first figure)."""
        return self.c1_mean - self.c3_mean

    def row(self) -> dict[str, Any]:
        """The JSON row of ``hrcopt simulate`` (published columns, paper's names for I1, I2)."""
        d = asdict(self)
        out: dict[str, float | None] = {"I1": self.i1, "I2": self.i2}
        for key in ROW_FIELDS[2:]:
            out[key] = d[key]
        if self.estimates is not None:
            out.update(uncertainty(self.estimates))  # type: ignore[arg-type]
        return out

    @classmethod
    def from_stats(cls, i1: float, i2: float, games: int | None, c3: tuple, c1: tuple, error_ratio: float,
                   estimates: dict[str, Estimate] | None = None) -> PointResult:
        """From (mean, std, min, max) of C3 and of C1 and the C3 games' mean error ratio."""
        i3 = max(0.0, 1.0 - (i1 + i2))
        return cls(
            float(i1), float(i2), games,
            float(c3[0]), float(c1[0]), float(c3[1]), float(c1[1]),
            None if c3[2] is None else float(c3[2]), None if c3[3] is None else float(c3[3]),
            None if c1[2] is None else float(c1[2]), None if c1[3] is None else float(c1[3]),
            time_improvement(float(c1[0]), float(c3[0])), human_error_reduction(i3, float(error_ratio)), float(error_ratio),
            estimates,
        )

    @classmethod
    def exact_many(cls, i1: Sequence[float], i2: Sequence[float], games: int | None, c3_mean: Sequence[float],
                   c3_std: Sequence[float], c1_mean: Sequence[float], c1_std: Sequence[float],
                   error_ratio: Sequence[float]) -> list[PointResult]:
        """:meth:`from_stats` of many exact points at once (no minimum or maximum): Eq. 16 and 17
        computed for all of them together."""
        i1, i2 = np.asarray(i1, dtype=float), np.asarray(i2, dtype=float)
        a_mean, a_std = np.asarray(c3_mean, dtype=float), np.asarray(c3_std, dtype=float)
        b_mean, b_std = np.asarray(c1_mean, dtype=float), np.asarray(c1_std, dtype=float)
        ratio = np.asarray(error_ratio, dtype=float)
        i3 = np.maximum(0.0, 1.0 - (i1 + i2))
        improvement = (b_mean - a_mean) / b_mean * 100.0  # Eq. 16
        with np.errstate(divide="ignore", invalid="ignore"):
            reduction = np.where(np.round(i3, 2) == 0, 0.0, (i3 - ratio) / i3 * 100.0)  # Eq. 17
        out: list[PointResult] = []
        new, append, rest = object.__new__, out.append, (games, None, None, None, None, None)
        for row in zip(i1.tolist(), i2.tolist(), a_mean.tolist(), b_mean.tolist(), a_std.tolist(), b_std.tolist(),
                       improvement.tolist(), reduction.tolist(), ratio.tolist()):
            point = new(cls)
            point.__dict__.update(zip(_EXACT_FIELDS, row + rest))
            append(point)
        return out


_EXACT_FIELDS = ("i1", "i2", "c3_mean", "c1_mean", "c3_std", "c1_std", "time_improvement", "human_error_reduction", "error_ratio",
                 "games", "c3_min", "c3_max", "c1_min", "c1_max", "estimates")

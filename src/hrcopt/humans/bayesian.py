"""A learned human model: a Dirichlet posterior over the human's action probabilities.

C3 (Eq. 14, 15) and the optimal solver need I1, I2, I3 (Sec. 5.4.1), which the paper assumes
known. A robot that does not know its human starts from a Dirichlet(alpha_g, alpha_w, alpha_b)
prior over (P(g), P(w), P(b)) and, after each human action it sees, adds one to that action's
count (the Dirichlet is conjugate to the i.i.d. categorical human of Sec. 5.4.1). Its estimate
of the human is the posterior mean, ``(alpha + counts) / sum(alpha + counts)``, which it feeds
to C3's choice or to the optimal solver as a :class:`~hrcopt.humans.HumanModel`.

The paper's conclusion names this as future work ("a predictive function to estimate human
behavior"); nothing here changes the task, the method or the strategy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import InvalidProbabilityError, UnknownActionError
from hrcopt.humans.model import HUMAN_ACTIONS, HumanModel


def _prior(alpha: Sequence[float]) -> tuple[float, float, float]:
    values = tuple(alpha)
    if len(values) != 3:
        raise InvalidProbabilityError(f"a Dirichlet prior has three concentrations (alpha_g, alpha_w, alpha_b), got {alpha!r}")
    out = []
    for name, a in zip(("alpha_g", "alpha_w", "alpha_b"), values):
        try:
            x = float(a)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"{name} must be a number > 0, got {a!r}") from None
        if not math.isfinite(x) or x <= 0:
            raise InvalidProbabilityError(f"{name} must be a finite number > 0 (a Dirichlet concentration), got {a!r}")
        out.append(x)
    return tuple(out)  # type: ignore[return-value]


@dataclass(frozen=True)
class DirichletHuman:
    """The robot's belief about the human: Dirichlet(``alpha`` + ``counts``).

    ``alpha``: the prior concentrations (alpha_g, alpha_w, alpha_b), all > 0; (1, 1, 1), the
    default, is uniform over the simplex. ``counts``: the human actions seen so far."""

    alpha: tuple[float, float, float] = (1.0, 1.0, 1.0)
    counts: tuple[int, int, int] = (0, 0, 0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", _prior(self.alpha))
        counts = tuple(self.counts)
        if len(counts) != 3 or any(isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0 for c in counts):
            raise InvalidProbabilityError(f"counts are three integers >= 0 (g, w, b seen), got {self.counts!r}")
        object.__setattr__(self, "counts", tuple(int(c) for c in counts))

    @classmethod
    def from_prior_mean(cls, model: HumanModel, strength: float) -> DirichletHuman:
        """The prior centred on ``model`` (I1, I2, I3) worth ``strength`` pseudo-actions: a robot
        told roughly who its human is. Every concentration must stay > 0 (I3 = 0 is not allowed:
        give a strength and a model with all three probabilities > 0)."""
        try:
            s = float(strength)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"prior strength must be a number > 0, got {strength!r}") from None
        if not math.isfinite(s) or s <= 0:
            raise InvalidProbabilityError(f"prior strength must be a number > 0, got {strength!r}")
        return cls(tuple(s * p for p in model.as_array()))

    # -- belief update -----------------------------------------------------------------------
    def update(self, action: str) -> DirichletHuman:
        """The posterior after seeing one human action (g, w or b)."""
        try:
            k = HUMAN_ACTIONS.index(action)
        except ValueError:
            raise UnknownActionError(f"unknown human action {action!r}; expected one of {', '.join(HUMAN_ACTIONS)}") from None
        counts = list(self.counts)
        counts[k] += 1
        return DirichletHuman(self.alpha, tuple(counts))

    def observe(self, actions: Iterable[str]) -> DirichletHuman:
        """The posterior after a sequence of human actions."""
        belief = self
        for a in actions:
            belief = belief.update(a)
        return belief

    # -- estimates ---------------------------------------------------------------------------
    @property
    def concentration(self) -> np.ndarray:
        return np.array(self.alpha) + np.array(self.counts)

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean of (P(g), P(w), P(b))."""
        c = self.concentration
        return c / c.sum()

    @property
    def std(self) -> np.ndarray:
        """Posterior standard deviation of each probability (Dirichlet marginals are Beta)."""
        c = self.concentration
        a0 = c.sum()
        m = c / a0
        return np.sqrt(m * (1 - m) / (a0 + 1))

    def model(self, resolution: float | None = None) -> HumanModel:
        """The posterior mean as a HumanModel; with ``resolution`` (e.g. 0.01) I1 and I2 are
        rounded to that grid, so a robot can cache its decisions per estimate. I1 + I2 stays
        in (0, 1]: when both round to 0, the larger of the two is set to ``resolution``."""
        return estimate_model(self.mean, resolution)


def estimate_model(mean: Sequence[float], resolution: float | None = None) -> HumanModel:
    """A HumanModel from estimated (P(g), P(w), P(b)), optionally rounded (see
    :meth:`DirichletHuman.model`)."""
    g, w = float(mean[0]), float(mean[1])
    if resolution is None:
        return HumanModel(g, min(w, 1.0 - g))
    key = rounded_key(np.array([[g, w]]), resolution)[0]
    return model_of_key(key, resolution)


def rounded_key(means: np.ndarray, resolution: float) -> np.ndarray:
    """Integer keys (round(I1 / resolution), round(I2 / resolution)) of estimated (I1, I2)
    rows, kept a valid model: I1 + I2 <= 1 and > 0 (vectorized; used to cache decisions)."""
    if not (isinstance(resolution, (int, float)) and 0 < resolution <= 0.5):
        raise InvalidProbabilityError(f"resolution must be a number in (0, 0.5], got {resolution!r}")
    steps = int(round(1.0 / resolution))
    if abs(steps * resolution - 1.0) > 1e-9:
        raise InvalidProbabilityError(f"resolution must divide 1 (0.1, 0.05, 0.01...), got {resolution!r}")
    raw = np.asarray(means, dtype=float)[:, :2]
    keys = np.rint(raw * steps).astype(np.int64)
    over = keys.sum(axis=1) - steps
    # too much mass after rounding: take it from the larger of the two; none: give it to it
    larger = np.where(raw[:, 0] >= raw[:, 1], 0, 1)
    rows = np.arange(keys.shape[0])
    keys[rows, larger] -= np.maximum(over, 0)
    empty = keys.sum(axis=1) == 0
    keys[rows[empty], larger[empty]] = 1
    return keys


def model_of_key(key: Sequence[int], resolution: float) -> HumanModel:
    steps = int(round(1.0 / resolution))
    return HumanModel(round(int(key[0]) / steps, 10), round(int(key[1]) / steps, 10))


__all__ = ["DirichletHuman", "estimate_model", "model_of_key", "rounded_key"]

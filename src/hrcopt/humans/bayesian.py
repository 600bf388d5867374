"""A learned human model: a Dirichlet posterior over a human's action probabilities.

C3 (Eq. 14, 15) and the optimal solver need the human's probabilities (I1, I2, I3 of Sec.
5.4.1), which the paper assumes known. A robot that does not know its human starts from a
Dirichlet(alpha) prior over the probabilities of the human's actions (g, w, b for the assembly
task; any actions for another task) and, after each human action it sees, adds one to that
action's count (the Dirichlet is conjugate to the i.i.d. categorical human of Sec. 5.4.1). Its
estimate of the human is the posterior mean, ``(alpha + counts) / sum(alpha + counts)``: the
belief is itself a behaviour model (:meth:`DirichletHuman.action_probabilities`), and
:meth:`DirichletHuman.model` rounds it so that a robot can cache its decisions per estimate.

The paper's conclusion names this as future work ("a predictive function to estimate human
behavior"); nothing here changes the task, the method or the strategy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.errors import InvalidProbabilityError, UnknownActionError
from hrcopt.humans.model import ActionDistribution, _over_agent

#: The actions of a belief that names none: three, as the paper's human's (g, w, b).
DEFAULT_ACTIONS = ("g", "w", "b")


def _prior(alpha: Sequence[float], actions: tuple[str, ...]) -> tuple[float, ...]:
    values = tuple(alpha)
    if len(values) != len(actions):
        raise InvalidProbabilityError(
            f"a Dirichlet prior over the actions {', '.join(actions)} has {len(actions)} concentrations, got {alpha!r}"
        )
    out = []
    for name, a in zip(actions, values):
        try:
            x = float(a)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"alpha_{name} must be a number > 0, got {a!r}") from None
        if not math.isfinite(x) or x <= 0:
            raise InvalidProbabilityError(f"alpha_{name} must be a finite number > 0 (a Dirichlet concentration), got {a!r}")
        out.append(x)
    return tuple(out)


@dataclass(frozen=True)
class DirichletHuman:
    """The robot's belief about a human: Dirichlet(``alpha`` + ``counts``) over the
    probabilities of ``actions`` (g, w, b by default).

    ``alpha``: the prior concentrations, all > 0; all 1, the default, is uniform over the
    simplex. ``counts``: the human actions seen so far."""

    alpha: tuple[float, ...] = (1.0, 1.0, 1.0)
    counts: tuple[int, ...] | None = None
    actions: tuple[str, ...] = DEFAULT_ACTIONS

    def __post_init__(self) -> None:
        actions = tuple(self.actions)
        if len(actions) < 2 or len(set(actions)) != len(actions):
            raise InvalidProbabilityError(f"a Dirichlet belief needs at least two distinct actions, got {self.actions!r}")
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "alpha", _prior(self.alpha, actions))
        counts = (0,) * len(actions) if self.counts is None else tuple(self.counts)
        if len(counts) != len(actions) or any(isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0 for c in counts):
            raise InvalidProbabilityError(f"counts are {len(actions)} integers >= 0 (actions {', '.join(actions)} seen), got {self.counts!r}")
        object.__setattr__(self, "counts", tuple(int(c) for c in counts))

    @classmethod
    def from_prior_mean(cls, model: Any, strength: float, actions: tuple[str, ...] = DEFAULT_ACTIONS) -> DirichletHuman:
        """The prior centred on ``model`` (a behaviour with ``probabilities``, or a mapping action -> probability)
        worth ``strength`` pseudo-actions: a robot told roughly who its human is. Every
        concentration must stay > 0 (give a model with every probability > 0)."""
        try:
            s = float(strength)
        except (TypeError, ValueError):
            raise InvalidProbabilityError(f"prior strength must be a number > 0, got {strength!r}") from None
        if not math.isfinite(s) or s <= 0:
            raise InvalidProbabilityError(f"prior strength must be a number > 0, got {strength!r}")
        probabilities = model.probabilities if hasattr(model, "probabilities") else dict(model)
        return cls(tuple(s * float(probabilities.get(a, 0.0)) for a in actions), None, actions)

    # -- belief update -----------------------------------------------------------------------
    def index(self, action: str) -> int:
        try:
            return self.actions.index(action)
        except ValueError:
            raise UnknownActionError(f"unknown human action {action!r}; expected one of {', '.join(self.actions)}") from None

    def update(self, action: str) -> DirichletHuman:
        """The posterior after seeing one human action."""
        counts = list(self.counts)  # type: ignore[arg-type]
        counts[self.index(action)] += 1
        return DirichletHuman(self.alpha, tuple(counts), self.actions)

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
        """Posterior mean of the action probabilities."""
        c = self.concentration
        return c / c.sum()

    @property
    def std(self) -> np.ndarray:
        """Posterior standard deviation of each probability (Dirichlet marginals are Beta)."""
        c = self.concentration
        a0 = c.sum()
        m = c / a0
        return np.sqrt(m * (1 - m) / (a0 + 1))

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        """The posterior mean on the agent's actions (the belief as a behaviour model)."""
        return _over_agent(dict(zip(self.actions, self.mean.tolist())), agent, "the Dirichlet belief")

    def model(self, resolution: float | None = None) -> Any:
        """The posterior mean as a model (:func:`model_of_probabilities`); with ``resolution`` (e.g. 0.01) the
        probabilities are rounded to that grid (:func:`rounded_key`)."""
        if resolution is None:
            return model_of_probabilities(self.mean, self.actions)
        return model_of_key(rounded_key(self.mean[None, :], resolution)[0], resolution, self.actions)


def model_of_probabilities(probabilities: Sequence[float], actions: tuple[str, ...] = DEFAULT_ACTIONS) -> ActionDistribution:
    """The human of these probabilities over ``actions``: an :class:`ActionDistribution`
    whose last probability is the complement of the others (:meth:`ActionDistribution.complement`)."""
    return ActionDistribution.complement(probabilities, actions)


def _steps(resolution: float) -> int:
    if not (isinstance(resolution, (int, float)) and 0 < resolution <= 0.5):
        raise InvalidProbabilityError(f"resolution must be a number in (0, 0.5], got {resolution!r}")
    steps = int(round(1.0 / resolution))
    if abs(steps * resolution - 1.0) > 1e-9:
        raise InvalidProbabilityError(f"resolution must divide 1 (0.1, 0.05, 0.01...), got {resolution!r}")
    return steps


def rounded_key(means: np.ndarray, resolution: float) -> np.ndarray:
    """Integer keys round(p / resolution) of the estimated probabilities of all actions but the
    last (rows of ``means``), kept a valid model: their sum at most 1 (the excess taken from the
    larger), and not all 0 (the larger of them set to one step: for the assembly task, I1 + I2
    > 0, a human who only errs never finishes). Vectorized; used to cache decisions."""
    steps = _steps(resolution)
    raw = np.asarray(means, dtype=float)[:, :-1]
    keys = np.rint(raw * steps).astype(np.int64)
    over = keys.sum(axis=1) - steps
    larger = np.argmax(raw, axis=1)
    rows = np.arange(keys.shape[0])
    keys[rows, larger] -= np.maximum(over, 0)
    empty = keys.sum(axis=1) == 0
    keys[rows[empty], larger[empty]] = 1
    return keys


def probabilities_of_keys(keys: np.ndarray, resolution: float) -> np.ndarray:
    """The probabilities [Q, K] of rounded keys [Q, K - 1] (:func:`rounded_key`): each of the
    first K - 1 the key's share round(key / steps, 10), at most what the previous ones leave, the
    last the complement max(0, 1 - sum) (:meth:`ActionDistribution.complement`, the same
    floats), all rows at once."""
    steps = _steps(resolution)
    keys = np.asarray(keys, dtype=np.int64).reshape(-1, np.shape(keys)[-1])
    if np.any((keys < 0) | (keys > steps)):
        raise InvalidProbabilityError(f"rounded keys must be integers in [0, {steps}] at resolution {resolution}, "
                                      f"got {keys[np.any((keys < 0) | (keys > steps), axis=1)][0].tolist()}")
    share = np.array([round(i / steps, 10) for i in range(steps + 1)])  # Python's correctly rounded round, as the models'
    out = np.zeros((keys.shape[0], keys.shape[1] + 1))
    used = np.zeros(keys.shape[0])
    for i in range(keys.shape[1]):
        out[:, i] = share[keys[:, i]] if i == 0 else np.minimum(share[keys[:, i]], 1.0 - used)
        used = used + out[:, i]
    out[:, -1] = np.maximum(0.0, 1.0 - used)
    return out


def model_of_key(key: Sequence[int], resolution: float, actions: tuple[str, ...] = DEFAULT_ACTIONS) -> Any:
    """The model of a rounded key (:func:`rounded_key`)."""
    return model_of_probabilities(probabilities_of_keys(np.asarray(key)[None], resolution)[0].tolist(), actions)


__all__ = ["DirichletHuman", "model_of_key", "model_of_probabilities", "probabilities_of_keys", "rounded_key"]

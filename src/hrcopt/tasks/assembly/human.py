"""The human of the assembly task's simulations (Sec. 5.4.1): I1, I2 and I3.

Each turn the human draws an action i.i.d. with P(A_h,g) = I1, P(A_h,w) = I2 and
P(A_h,b) = I3 = 1 - (I1 + I2), with 0 < I1 + I2 <= 1. :class:`HumanModel` is that
distribution over the actions g, w, b, an :class:`~hrcopt.humans.ActionDistribution` made from
the paper's two numbers: everything that takes a human's behaviour takes it.
:func:`paper_grid` is the grid of 65 humans of Sec. 5.4.3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.errors import InvalidProbabilityError
from hrcopt.humans.model import ActionDistribution, _over_agent, simplex_points
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS

__all__ = ["HumanModel", "paper_grid"]


def _probability(value: object, name: str) -> float:
    if isinstance(value, bool):
        raise InvalidProbabilityError(f"{name} must be a probability in [0, 1], got {value!r}")
    try:
        p = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidProbabilityError(f"{name} must be a probability in [0, 1], got {value!r}") from None
    if math.isnan(p) or not 0.0 <= p <= 1.0:
        raise InvalidProbabilityError(f"{name} must be a probability in [0, 1], got {value!r}")
    return p


class HumanModel(ActionDistribution):
    """The human's action probabilities (I1, I2, I3) of Sec. 5.4.1 over the actions g, w, b;
    ``i3`` = 1 - (I1 + I2), the probability of an error. Its hash is computed once (a model
    keys the caches of robots and policies)."""

    i1: float
    i2: float
    i3: float

    def __init__(self, i1: float, i2: float) -> None:
        p1 = _probability(i1, "I1")
        p2 = _probability(i2, "I2")
        if p1 + p2 > 1.0 + 1e-9:
            raise InvalidProbabilityError(f"I1 + I2 must be <= 1, got I1={i1!r} + I2={i2!r} = {p1 + p2:g}")
        if p1 + p2 <= 0.0:
            raise InvalidProbabilityError(
                f"I1 + I2 must be > 0 (a human who only errs never finishes), got I1={i1!r}, I2={i2!r}"
            )
        p3 = max(0.0, 1.0 - (p1 + p2))
        object.__setattr__(self, "i1", p1)
        object.__setattr__(self, "i2", p2)
        object.__setattr__(self, "i3", p3)
        object.__setattr__(self, "probabilities", {"g": p1, "w": p2, "b": p3})
        object.__setattr__(self, "_hash", hash((p1, p2)))

    @classmethod
    def of(cls, behaviour: Any) -> HumanModel:
        """The (I1, I2) view of a distribution over g, w, b (a fitted population's mean, say)."""
        p = behaviour.probabilities
        unknown = sorted(set(p) - set(HUMAN_ACTIONS))
        if unknown:
            raise InvalidProbabilityError(f"the assembly task's human plays g, w, b; the model gives a probability to {unknown[0]!r}")
        return cls(p.get("g", 0.0), p.get("w", 0.0))

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not HumanModel:
            return NotImplemented
        return self.i1 == other.i1 and self.i2 == other.i2  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return self._hash  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        return f"HumanModel(i1={self.i1!r}, i2={self.i2!r})"

    def __reduce__(self):  # noqa: ANN204 - pickled by its two numbers
        return HumanModel, (self.i1, self.i2)

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        """(I1, I2, I3) on the agent's g, w, b, whatever the state (i.i.d., Sec. 5.4.1)."""
        if agent.action_names == HUMAN_ACTIONS:
            return dict(self.probabilities)
        return _over_agent(self.probabilities, agent, f"the human model (I1={self.i1:g}, I2={self.i2:g})")

    def labels(self) -> dict[str, float]:
        """The model as the columns of a result row: I1 and I2."""
        return {"I1": self.i1, "I2": self.i2}

    def as_array(self) -> np.ndarray:
        return np.array([self.i1, self.i2, self.i3])

    def sample(self, rng: np.random.Generator, size: int | None = None) -> str | list[str]:
        """Draw human actions i.i.d. from (I1, I2, I3) with the given generator."""
        p = self.as_array() / self.as_array().sum()
        if size is None:
            return HUMAN_ACTIONS[int(rng.choice(3, p=p))]
        return [HUMAN_ACTIONS[int(k)] for k in rng.choice(3, p=p, size=size)]


def paper_grid() -> tuple[HumanModel, ...]:
    """The 65 human models of Sec. 5.4.3: I1, I2 in {0, 0.1, ..., 1}, I1 + I2 <= 1, except
    I1 = I2 = 0, in the authors' order (I1 outer, I2 inner)."""
    return tuple(HumanModel(p["g"], p["w"]) for p in simplex_points(HUMAN_ACTIONS, ("b",), 0.1))

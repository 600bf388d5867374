"""Human behaviour models: the protocol every task's human uses, and its two fixed forms.

A model gives, in a state of the task, the probability of each of a human agent's actions
(:meth:`HumanBehaviour.action_probabilities`). The simulation draws the human's action from
it (by inversion of one uniform number, so that two robots can be compared on the same
humans: the paired games of Sec. 5.4.4); the robot reads it for Eq. 15 and for planning.

* :class:`HumanModel` is the stochastic human of Sec. 5.4.1: each turn the human draws an
  action i.i.d. with P(A_h,g) = I1, P(A_h,w) = I2 and P(A_h,b) = I3 = 1 - (I1 + I2), with
  0 < I1 + I2 <= 1 (the assembly task's actions g, w, b).
* :class:`ActionDistribution` is the same i.i.d. human for any task: a probability per action
  name (a scenario file's ``[behaviour]``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.core.utility import check_probabilities
from hrcopt.errors import InvalidProbabilityError, UnknownActionError

HUMAN_ACTIONS = ("g", "w", "b")


@runtime_checkable
class HumanBehaviour(Protocol):
    """A human's behaviour: the probability of each of ``agent``'s actions in ``state``."""

    def action_probabilities(self, state: Any, agent: Agent) -> Mapping[str, float]: ...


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


def _over_agent(probabilities: Mapping[str, float], agent: Agent, model: str) -> dict[str, float]:
    """The probabilities on the agent's actions, in its order (an action the model does not
    name has probability 0; a name the agent does not have is an error)."""
    unknown = [a for a in probabilities if a not in agent.action_names]
    if unknown:
        raise UnknownActionError(
            f"{model} gives a probability to {unknown[0]!r}, which {agent.kind} {agent.name!r} cannot do; "
            f"its actions are {', '.join(agent.action_names)}"
        )
    return {a: float(probabilities.get(a, 0.0)) for a in agent.action_names}


@dataclass(frozen=True)
class HumanModel:
    """The human's action probabilities (I1, I2, I3) of Sec. 5.4.1 over the actions g, w, b;
    ``i3`` = 1 - (I1 + I2), the probability of an error. Its hash is computed once (a model
    keys the caches of robots and policies)."""

    i1: float
    i2: float

    def __post_init__(self) -> None:
        i1 = _probability(self.i1, "I1")
        i2 = _probability(self.i2, "I2")
        if i1 + i2 > 1.0 + 1e-9:
            raise InvalidProbabilityError(f"I1 + I2 must be <= 1, got I1={self.i1!r} + I2={self.i2!r} = {i1 + i2:g}")
        if i1 + i2 <= 0.0:
            raise InvalidProbabilityError(
                f"I1 + I2 must be > 0 (a human who only errs never finishes), got I1={self.i1!r}, I2={self.i2!r}"
            )
        object.__setattr__(self, "i1", i1)
        object.__setattr__(self, "i2", i2)
        object.__setattr__(self, "i3", max(0.0, 1.0 - (i1 + i2)))
        object.__setattr__(self, "_hash", hash((i1, i2)))

    def __hash__(self) -> int:
        return self._hash  # type: ignore[attr-defined]

    @property
    def probabilities(self) -> dict[str, float]:
        return {"g": self.i1, "w": self.i2, "b": self.i3}

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        """(I1, I2, I3) on the agent's g, w, b, whatever the state (i.i.d., Sec. 5.4.1)."""
        if agent.action_names == HUMAN_ACTIONS:
            return self.probabilities
        return _over_agent(self.probabilities, agent, f"the human model (I1={self.i1:g}, I2={self.i2:g})")

    def as_array(self) -> np.ndarray:
        return np.array([self.i1, self.i2, self.i3])

    def sample(self, rng: np.random.Generator, size: int | None = None) -> str | list[str]:
        """Draw human actions i.i.d. from (I1, I2, I3) with the given generator."""
        p = self.as_array() / self.as_array().sum()
        if size is None:
            return HUMAN_ACTIONS[int(rng.choice(3, p=p))]
        return [HUMAN_ACTIONS[int(k)] for k in rng.choice(3, p=p, size=size)]


@dataclass(frozen=True)
class ActionDistribution:
    """An i.i.d. human for any task: ``probabilities`` maps action names to probabilities
    (each in [0, 1], summing to 1); the same every turn, whatever the state. Its hash is
    computed when asked (it hashes action names, which differ from one process to another: a
    hash kept in the object would be wrong in another process once pickled)."""

    probabilities: Mapping[str, float]

    def __post_init__(self) -> None:
        if not self.probabilities:
            raise InvalidProbabilityError("a human's action distribution needs at least one action")
        object.__setattr__(self, "probabilities", check_probabilities(self.probabilities, "human behaviour"))

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.probabilities.items())))

    def action_probabilities(self, state: Any, agent: Agent) -> dict[str, float]:
        return _over_agent(self.probabilities, agent, "the human's action distribution")


def inverse_draw(probabilities: Mapping[str, float], u: float) -> str:
    """The action whose cumulative-probability interval holds ``u`` in [0, 1) (inversion):
    the same ``u`` gives the same action to every robot, the paired games of Sec. 5.4.4."""
    total = 0.0
    last = None
    for action, p in probabilities.items():
        if p <= 0:
            continue
        total += p
        last = action
        if u < total:
            return action
    if last is None:
        raise InvalidProbabilityError(f"no action has a positive probability in {dict(probabilities)}")
    return last


def paper_grid() -> tuple[HumanModel, ...]:
    """The 65 human models of Sec. 5.4.3: I1, I2 in {0, 0.1, ..., 1}, I1 + I2 <= 1, except
    I1 = I2 = 0, in the authors' order (I1 outer, I2 inner)."""
    steps = [round(0.1 * k, 1) for k in range(11)]
    return tuple(HumanModel(a, b) for a in steps for b in steps if a + b <= 1.0 + 1e-9 and (a, b) != (0.0, 0.0))

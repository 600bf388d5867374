"""The stochastic human of Sec. 5.4.1: each turn the human draws an action i.i.d. with
P(A_h,g) = I1, P(A_h,w) = I2 and P(A_h,b) = I3 = 1 - (I1 + I2), with 0 < I1 + I2 <= 1."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import InvalidProbabilityError

HUMAN_ACTIONS = ("g", "w", "b")


def _probability(value: object, name: str) -> float:
    try:
        p = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidProbabilityError(f"{name} must be a probability in [0, 1], got {value!r}") from None
    if math.isnan(p) or not 0.0 <= p <= 1.0:
        raise InvalidProbabilityError(f"{name} must be a probability in [0, 1], got {value!r}")
    return p


@dataclass(frozen=True)
class HumanModel:
    """The human's action probabilities (I1, I2, I3) of Sec. 5.4.1."""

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

    @property
    def i3(self) -> float:
        """I3 = 1 - (I1 + I2), the probability of an error."""
        return max(0.0, 1.0 - (self.i1 + self.i2))

    @property
    def probabilities(self) -> dict[str, float]:
        return {"g": self.i1, "w": self.i2, "b": self.i3}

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
    steps = [round(0.1 * k, 1) for k in range(11)]
    return tuple(HumanModel(a, b) for a in steps for b in steps if a + b <= 1.0 + 1e-9 and (a, b) != (0.0, 0.0))

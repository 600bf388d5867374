"""Checks of the gutter task's parameters: a bad value raises InvalidGameError naming it and the
range expected."""

from __future__ import annotations

import math

import numpy as np

from hrcopt.errors import InvalidGameError


def number(value: object, what: str, low: float | None = None, high: float | None = None,
           low_open: bool = False) -> float:
    """``value`` as a finite float in the given range, or InvalidGameError naming it."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidGameError(f"{what} must be a number, got {value!r}") from None
    bad = not math.isfinite(x) or (low is not None and (x <= low if low_open else x < low)) or (high is not None and x > high)
    if bad:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        bracket = "(" if low_open else "["
        raise InvalidGameError(f"{what} must be in {bracket}{lo}, {hi}], got {value!r}")
    return x


def count(value: object, what: str, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum`` (a bool is not a count), or InvalidGameError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidGameError(f"{what} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def generator(rng: object, what: str = "rng") -> np.random.Generator:
    """``rng`` if it is a numpy Generator (every random draw takes one), else InvalidGameError."""
    if not isinstance(rng, np.random.Generator):
        raise InvalidGameError(f"{what} must be a numpy.random.Generator (numpy.random.default_rng(seed)), "
                               f"got {type(rng).__name__}")
    return rng

"""Agents and their actions (Sec. 3, Eq. 2-4): a duration t_{A_{i,a}} is 0 or within
[1e-3, 1e6] s (what Eq. 12 can divide by and sum), and every way a duration enters the library
accepts and refuses the same values, with InvalidDurationError naming the value."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrcopt.core import Action, Agent, Iteration
from hrcopt.core.agents import check_duration, duration_or_none, durations_or_none
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import HrcoptError, InvalidDurationError
from hrcopt.tasks.assembly.rules import parse_durations

ACCEPTED = [0, 0.0, -0.0, 1e-3, 0.5, 20, 20.0, 1e6, np.float64(7.5), np.int64(3), True, "20"]
REFUSED = [5e-4, -1e-3, -1, 1e6 + 1, math.nan, math.inf, -math.inf, 10**400, "x", None, (1.0,)]


@dataclass(frozen=True)
class Anything:
    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return 1.0


def ways_in(value: object) -> dict[str, object]:
    """The duration ``value`` through each way in: what each returned, or the error it raised."""
    agent = Agent("a", "robot", (Action("g", 1.0, units=1.0), Action("w", 0.0)))
    iteration = Iteration((agent,), Anything(), 1.0)
    ways = {
        "check_duration": lambda: check_duration(value, "t"),
        "Action": lambda: Action("g", value).duration,  # type: ignore[arg-type]
        "Agent.with_durations": lambda: agent.with_durations((value, 0.0)).durations[0],  # type: ignore[arg-type]
        "Iteration.with_durations": lambda: iteration.with_durations(((value, 0.0),), 1.0).durations[0][0],  # type: ignore[arg-type]
        "parse_durations": lambda: parse_durations((value, 0.0, value), "robot")[0],  # type: ignore[arg-type]
    }
    out: dict[str, object] = {}
    for name, way in ways.items():
        try:
            out[name] = way()
        except HrcoptError as error:
            out[name] = error
    return out


@pytest.mark.parametrize("value", ACCEPTED, ids=repr)
def test_a_duration_in_range_is_the_same_float_through_every_way_in(value):
    expected = float(value)
    assert expected == 0 or 1e-3 <= expected <= 1e6
    got = ways_in(value)
    assert all(type(v) is float and v == expected for v in got.values()), got
    assert duration_or_none(value) == expected and durations_or_none((value, value)) == (expected, expected)


@pytest.mark.parametrize("value", REFUSED, ids=lambda v: repr(v)[:20])
def test_a_duration_out_of_range_or_not_a_number_is_refused_by_every_way_in_naming_it(value):
    got = ways_in(value)
    assert all(isinstance(v, InvalidDurationError) for v in got.values()), got
    shown = repr(value)
    assert all(shown in str(v) for v in got.values()), got
    assert duration_or_none(value) is None and durations_or_none((1.0, value)) is None


def test_a_number_too_large_for_a_float_is_out_of_range_not_an_overflow():
    with pytest.raises(InvalidDurationError, match="must be 0 or between 0.001 and 1e[+]06 s"):
        Action("g", 10**400)  # type: ignore[arg-type]
    with pytest.raises(InvalidDurationError, match="must be a number of seconds"):
        Action("g", "soon")  # type: ignore[arg-type]


def test_the_iteration_time_is_a_duration_above_zero():
    agent = Agent("a", "robot", (Action("g", 1.0, units=1.0), Action("w", 0.0)))
    iteration = Iteration((agent,), Anything(), 1.0)
    assert iteration.with_durations(((2.0, 0.0),), 2).iteration_time == 2.0
    for bad in (0, -0.0):
        with pytest.raises(HrcoptError, match="iteration time t must be > 0 s"):
            iteration.with_durations(((2.0, 0.0),), bad)
    for bad in (math.nan, -2.0, 10**400):
        with pytest.raises(InvalidDurationError, match="iteration time t must be 0 or between"):
            iteration.with_durations(((2.0, 0.0),), bad)


@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**7, 10**7)))
def test_every_number_is_accepted_exactly_when_it_is_0_or_within_the_range(value):
    seconds = float(value)
    expected = seconds if seconds == 0 or 1e-3 <= seconds <= 1e6 else None
    assert duration_or_none(value) == expected
    got = ways_in(value)
    if expected is None:
        assert all(isinstance(v, InvalidDurationError) for v in got.values()), got
    else:
        assert all(v == expected for v in got.values()), got

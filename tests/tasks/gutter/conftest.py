"""What the gutter tests share: the task with its default parameters, the evaluation starts,
and value iteration trained under both metric sets (trained once per test session)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.core.task import Turn
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.gutter import (
    TIME_AND_POSTURE,
    TIME_ONLY,
    GutterState,
    GutterTask,
    angle_name,
    evaluate,
    train_value_iteration,
)

TASK = GutterTask()
STARTS = np.tile([-0.4, -0.3, -0.2, -0.1, 0.1, 0.2, 0.3, 0.4], 3)


def pd_action(state: GutterState, kp: float = 60.0, kd: float = 25.0) -> str:
    """A hand-written robot, independent of any learning: the allowed angle (|angle| <= 30)
    nearest to -kp C_b - kd velocity."""
    x, v = state.observation
    target = -kp * x - kd * v
    allowed = [a for a in TASK.robot_angles if abs(a) <= 30]
    return angle_name(min(allowed, key=lambda a: abs(a - target)))


def pd_robot(turn: Turn) -> str:
    """:func:`pd_action` as the robot's chooser in the core turn loop."""
    return pd_action(turn.start)


def assert_refused_naming(make, bad, words: str) -> None:
    """``make()`` raises our InvalidGameError saying ``words`` (a regex) and ending with the bad
    value the test passed (its repr), which is what the message must name."""
    with pytest.raises(InvalidGameError, match=words) as info:
        make()
    assert str(info.value).endswith(f"got {bad!r}")


@pytest.fixture(scope="session")
def trained():
    """Value iteration under both metric sets, and their measured behaviour (same starts, same
    human draws)."""
    out = {}
    for metrics in (TIME_ONLY, TIME_AND_POSTURE):
        training = train_value_iteration(TASK, metrics, curve_sweeps=30)
        out[metrics.name] = (training, evaluate(training.policy, STARTS, np.random.default_rng(11)))
    return out

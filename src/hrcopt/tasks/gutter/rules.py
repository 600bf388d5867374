"""The gutter task's constraint {G}, rewards {R} and metric sets (Sec. 3), written against the
one metric protocol of the core: a rule is a :class:`~hrcopt.core.RewardRule`,
``reward(profile, agent, progress, iteration) -> float``, and nothing else.

**What a rule reads.** Eq. 8's reward R(s, A_{2,a}) "evaluates the taken action A_{2,a}
(which leads to the new state s')", so a gutter rule needs the physical outcome of the step.
The iteration played in a state s (:meth:`GutterState.iteration
<hrcopt.tasks.gutter.task.GutterState.iteration>`) carries it in its named quantities:

* of the iteration: :data:`BALL_POSITION`, :data:`BALL_VELOCITY` (C_b and the ball's velocity
  in s) and :data:`GUTTER_CENTRE_QUANTITY` (C_g);
* of each action profile A (the human's one angle, one of the robot's angles):
  :data:`NEXT_BALL_POSITION` and :data:`NEXT_BALL_VELOCITY` (the ball in s') and
  :data:`HUMAN_POSTURE` (the angle the human holds during the step: the gutter's tilt), under
  the name ``outcome_key(name, A)``, e.g. ``next_ball_position[+3.5deg,+20deg]``
  (:func:`outcome_quantity` reads one).

So the rules are evaluated correctly on every profile of the iteration, by anything that
takes a core iteration (the utility function f_u, the iteration checker), and the transition
model of Eq. 8 and the simulated episodes compute R(s, A_2) the same way
(:func:`robot_reward`). Quantities are plain numbers (the core's iteration holds no arrays),
so the transition model calls the rules once per grid state, tremor node and robot angle.

* {G} (:class:`AngleConstraint`): angles must be in [-30°, 30°]; outside, the action is
  penalised in proportion to how far outside it is (the robot's command and the angle the
  human is made to hold). As a core constraint, G is 1 for an angle inside, -1 outside.
* {R} of time to completion (:class:`BallCentring`): the paper's ``R = -||C_b - C_g|| * lambda``,
  C_b after the step. Summed over the steps until the ball is centred and still, it is
  smaller the sooner the ball is there.
* {R} of human posture (:class:`HumanComfort`, ISO 11226 after Delleman and Dul 2007):
  ``-lambda_p * (degrees of the human's angle outside [-20°, 20°])``, the same "distance to
  the desired set times a gain" form as the paper's reward.
* {M}, {eps} (:data:`TIME_ONLY`, :data:`TIME_AND_POSTURE`): ``time_to_completion`` and
  ``posture`` as named in the catalogue of Table S1 (:mod:`hrcopt.metrics` defines and
  measures them), eps = 1 for both (Sec. 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.core import ActionProfile, Iteration, MetricSet, WeightedReward
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.tasks.gutter._checks import number

GUTTER_CENTRE = 0.0  # C_g, the desired position of the ball (m)
ANGLE_LIMIT = 30.0  # degrees, the constraint {G} of Sec. 3
COMFORT_LIMIT = 20.0  # degrees, the human-posture comfort range of Sec. 3
HUMAN, ROBOT = "human", "robot"  # agent 1 and agent 2 of Sec. 3

BALL_POSITION = "ball_position"
BALL_VELOCITY = "ball_velocity"
GUTTER_CENTRE_QUANTITY = "gutter_centre"
NEXT_BALL_POSITION = "next_ball_position"
NEXT_BALL_VELOCITY = "next_ball_velocity"
HUMAN_POSTURE = "human_posture"
OUTCOME_QUANTITIES = (NEXT_BALL_POSITION, NEXT_BALL_VELOCITY, HUMAN_POSTURE)


def angle_name(angle: float) -> str:
    """The action name of an angle in degrees, e.g. ``+20deg`` or ``-3.0625deg``: the shortest
    decimal that reads back to the same float (:func:`parse_angle` inverts it exactly)."""
    text = repr(float(angle))
    if text.endswith(".0"):
        text = text[:-2]
    return f"{text if text.startswith('-') else '+' + text}deg"


def parse_angle(name: str) -> float:
    """The angle (degrees) of an action name such as ``+20deg`` (or ``20``, ``20°``)."""
    text = str(name).strip().removesuffix("deg").removesuffix("°")
    try:
        return float(text)
    except ValueError:
        raise InvalidGameError(f"an angle action is a number of degrees such as '+20deg', got {name!r}") from None


def outcome_key(name: str, actions: Sequence[str]) -> str:
    """The name under which the iteration holds outcome quantity ``name`` of the action
    profile ``actions`` (one action name per agent, in order)."""
    return f"{name}[{','.join(actions)}]"


def outcome_quantity(iteration: Iteration, name: str, profile: ActionProfile) -> float:
    """Outcome quantity ``name`` (one of :data:`OUTCOME_QUANTITIES`) of ``profile``'s step."""
    return iteration.quantity(outcome_key(name, profile.actions))


@dataclass(frozen=True)
class StepOutcome:
    """What one step does physically, for one action profile: the ball's position C_b and
    velocity after it (in s'), and the angle the human holds during it (the tilt)."""

    ball_position: float
    ball_velocity: float
    human_posture: float

    def quantities(self, actions: Sequence[str]) -> dict[str, float]:
        """The iteration's quantities that hold this outcome of the profile ``actions``."""
        return dict(zip((outcome_key(name, actions) for name in OUTCOME_QUANTITIES),
                        (self.ball_position, self.ball_velocity, self.human_posture)))

    @classmethod
    def of(cls, iteration: Iteration, profile: ActionProfile) -> StepOutcome:
        """The outcome of ``profile``'s step, read back from the iteration."""
        return cls(*(outcome_quantity(iteration, name, profile) for name in OUTCOME_QUANTITIES))


def outside(angle, low: float, high: float) -> np.ndarray | float:
    """How many degrees ``angle`` lies outside [low, high] (0 inside; arrays elementwise)."""
    if isinstance(angle, (int, float)):
        a = float(angle)
        return max(0.0, low - a) + max(0.0, a - high)
    a = np.asarray(angle, dtype=float)
    return np.maximum(0.0, low - a) + np.maximum(0.0, a - high)


@dataclass(frozen=True)
class AngleConstraint:
    """{G} of Sec. 3: inclinations must be in [-limit, limit] degrees (30°). As a core
    :class:`~hrcopt.core.Constraint`, ``task_progress`` is 1 for an action whose angle is
    inside the range, -1 outside. "Other values will be penalised": as a reward rule, the
    step costs ``-penalty`` per degree outside, for the robot's commanded angle and for the
    angle the human is made to hold (the same for both agents: they share the gutter)."""

    limit: float = ANGLE_LIMIT
    penalty: float = 1.0

    def __post_init__(self) -> None:
        number(self.limit, "angle limit (degrees)", 0.0, 90.0, low_open=True)
        number(self.penalty, "constraint penalty (per degree)", 0.0)

    def violation(self, angle) -> np.ndarray | float:
        """Degrees outside [-limit, limit]."""
        return outside(angle, -self.limit, self.limit)

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return 1.0 if self.violation(parse_angle(profile.actions[agent])) == 0 else -1.0

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        robot = parse_angle(profile[ROBOT])
        posture = outcome_quantity(iteration, HUMAN_POSTURE, profile)
        return -self.penalty * (self.violation(robot) + self.violation(posture))


@dataclass(frozen=True)
class BallCentring:
    """The paper's reward (Sec. 3): ``R = -||C_b - C_g|| * lambda``, C_b the ball's position
    after the step (in s') and ``gain`` lambda per metre. Accumulated until the ball is
    centred and still, it measures time to completion (the longer the ball is away, the
    lower the sum)."""

    gain: float = 2.0

    def __post_init__(self) -> None:
        number(self.gain, "lambda of the ball-centring reward (per m)", 0.0)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        ball = outcome_quantity(iteration, NEXT_BALL_POSITION, profile)
        return -self.gain * abs(ball - iteration.quantity(GUTTER_CENTRE_QUANTITY))


@dataclass(frozen=True)
class HumanComfort:
    """Human posture (Sec. 3, ISO 11226 after Delleman and Dul 2007): holding the gutter at an
    angle outside [-comfort, comfort] degrees (20°) gets painful; the reward is ``-gain`` per
    degree outside, the distance to the comfortable set times a gain, like the paper's reward."""

    gain: float = 0.2
    comfort: float = COMFORT_LIMIT

    def __post_init__(self) -> None:
        number(self.gain, "lambda of the posture reward (per degree)", 0.0)
        number(self.comfort, "comfort limit (degrees)", 0.0, 90.0)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        posture = outcome_quantity(iteration, HUMAN_POSTURE, profile)
        return -self.gain * outside(posture, -self.comfort, self.comfort)


TIME_ONLY = MetricSet(
    "time",
    (WeightedReward(("time_to_completion",), BallCentring(), 1.0),),
    "time to completion only: R = -||C_b - C_g|| * lambda",
)
TIME_AND_POSTURE = MetricSet(
    "time+posture",
    (WeightedReward(("time_to_completion",), BallCentring(), 1.0), WeightedReward(("posture",), HumanComfort(), 1.0)),
    "time to completion and human posture (comfort in [-20°, 20°]), eps = 1 each",
)
METRIC_SETS: dict[str, MetricSet] = {m.name: m for m in (TIME_ONLY, TIME_AND_POSTURE)}


def get_metric_set(name: str | MetricSet) -> MetricSet:
    """A gutter metric set by name (``time``, ``time+posture``), or the given MetricSet. The
    registry's C1, C2, C3 are not offered: their rules read the assembly task's actions."""
    if isinstance(name, MetricSet):
        return name
    try:
        return METRIC_SETS[name]
    except (KeyError, TypeError):
        raise UnknownNameError(f"unknown gutter metric set {name!r}; expected one of {', '.join(METRIC_SETS)}") from None


def robot_reward(metrics: MetricSet, constraint: AngleConstraint, iteration: Iteration, profile: ActionProfile) -> float:
    """R(s, A_{2,a}) of Eq. 8 for the robot's action in ``profile`` in the iteration played in
    s: the constraint's penalty {G} plus the metric set's weighted rewards sum_m eps_m R_m
    (Eq. 7), every term through the one protocol ``reward(profile, agent, progress, iteration)``."""
    progress = tuple(constraint.task_progress(profile, i) for i in range(len(profile.actions)))
    robot = profile.agents.index(ROBOT)
    return constraint.reward(profile, robot, progress, iteration) + metrics.reward(profile, robot, progress, iteration)

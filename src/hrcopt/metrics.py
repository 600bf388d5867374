"""The catalogue of performance metrics {M} (Table 1 and Table S1 of the paper) and the reward
rules {R} that turn a metric into a reward of Eq. 7.

Two things live here, both addressed by name so that a scenario file (or another task module)
can pick them without touching the framework:

* :data:`CATALOGUE` holds one :class:`Metric` per metric of Table S1: its name, the task types
  it is used for (navigation, perception, management, manipulation, social, common) and the
  paper's definition. A metric that can be measured on a simulated task carries a ``measure``
  function over a :class:`GameRecord` (the moves actually played); the others (trust,
  cognitive load, persuasiveness...) need a human in the loop and have ``measure = None``.
  ``get_metric(name)`` returns one; ``register_metric`` adds a user's own.
* :data:`REWARD_RULES` holds the reward rules a :class:`~hrcopt.core.MetricSet` term can use:
  ``constant``, ``faster-agent-yields`` (Eq. 13), ``expected-time`` (Eq. 14) and
  ``posture-comfort`` (the human-posture metric of the gutter example, Sec. 3).
  ``reward_rule(name, **parameters)`` builds one.

The posture metric of the gutter-and-ball task (Sec. 3) is :data:`POSTURE`, named
``"posture"``: ``get_metric("posture").measure(record)`` is the mean ISO 11226-style
discomfort of the human's gutter angles, and ``reward_rule("posture-comfort", angles=...)`` the
matching reward rule. Both read the angle of a move from :attr:`Move.value` or from an action
name that is a number of degrees. :func:`posture_discomfort` is the scoring of one angle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from hrcopt.core.profiles import ActionProfile
from hrcopt.core.utility import Iteration
from hrcopt.errors import HrcoptError, InvalidGameError, UnknownNameError

TaskType = Literal["navigation", "perception", "management", "manipulation", "social", "common"]
TASK_TYPES: tuple[str, ...] = ("navigation", "perception", "management", "manipulation", "social", "common")


# ---------------------------------------------------------------------------------------------
# A played game: what a measurable metric is computed from.


@dataclass(frozen=True)
class Move:
    """One action an agent carried out: its name, duration t_{A_{i,a}} (s), its task progress
    G_{A_{i,a}} (Table 2: 1, 0 or -1) and, for continuous actions, its value (the gutter's
    angle in degrees for the gutter task of Sec. 3)."""

    agent: str
    kind: Literal["human", "robot"]
    action: str
    duration: float
    progress: float
    value: float | None = None


@dataclass(frozen=True)
class IterationRecord:
    """The moves of one iteration k, in the order played; ``order`` says whether the agents
    acted one after another (the iteration lasts the sum of the durations) or at once (it lasts
    as long as the longest move)."""

    moves: tuple[Move, ...]
    order: Literal["sequential", "simultaneous"] = "sequential"

    @property
    def time(self) -> float:
        durations = [m.duration for m in self.moves]
        if not durations:
            return 0.0
        return max(durations) if self.order == "simultaneous" else sum(durations)


@dataclass(frozen=True)
class GameRecord:
    """A whole played game (one puzzle, one gutter episode): its iterations in order."""

    iterations: tuple[IterationRecord, ...]

    @property
    def moves(self) -> tuple[Move, ...]:
        return tuple(m for it in self.iterations for m in it.moves)

    def agents(self, kind: str | None = None) -> tuple[str, ...]:
        return tuple(dict.fromkeys(m.agent for m in self.moves if kind is None or m.kind == kind))


def assembly_record(rows: Iterable[Any], durations: Any) -> GameRecord:
    """The GameRecord of an assembly game given its rows ``(human, robot, time)`` (as returned
    by :func:`hrcopt.tasks.assembly.replay`) and its :class:`~hrcopt.tasks.assembly.Durations`;
    G of each move follows Table 2."""
    human_g = {"g": 1.0, "w": 0.0, "b": -1.0}
    iterations = []
    for row in rows:
        moves = [Move("human", "human", row.human, durations.human_time(row.human), human_g[row.human])]
        if row.robot is not None:
            r = row.robot
            if r == "w":
                g = 0.0
            elif r == "g":
                g = -1.0 if row.human == "b" else 1.0
            else:
                g = 1.0 if row.human == "b" else -1.0
            moves.append(Move("robot", "robot", r, durations.robot_time(r), g))
        iterations.append(IterationRecord(tuple(moves)))
    return GameRecord(tuple(iterations))


# ---------------------------------------------------------------------------------------------
# Measures of the metrics that a simulated task can measure.


def time_to_completion(record: GameRecord) -> float:
    """Time to completion (Table S1, "the time needed to complete the task"): the sum of the
    iteration times; an iteration lasts the sum of its moves (sequential) or the longest one
    (simultaneous). In the assembly task it is the total time of Eq. 16."""
    return float(sum(it.time for it in record.iterations))


def number_of_human_errors(record: GameRecord) -> float:
    """Number of human errors (Table S1): human moves that make the task regress (G < 0,
    Table 2: the human's bad action b)."""
    return float(sum(1 for m in record.moves if m.kind == "human" and m.progress < 0))


def number_of_robot_errors(record: GameRecord) -> float:
    """Number of robot errors (Table S1, "the robot misinterpreting human desires"): robot
    moves that make the task regress (G < 0, Table 2: a g after a human error, a c when
    nothing was wrong)."""
    return float(sum(1 for m in record.moves if m.kind == "robot" and m.progress < 0))


def number_of_actions(record: GameRecord) -> float:
    """Number of actions (Table S1, "needed to accomplish the task from the human and the
    robot"): moves of every agent that change the task (G != 0). A wait (G = 0) is not an
    action: it does not do anything to the task."""
    return float(sum(1 for m in record.moves if m.progress != 0))


def human_idle_time(record: GameRecord) -> float:
    """Human idle time: for each human and each iteration, the iteration time minus the time
    the human spent on its own moves that change the task (G != 0); summed over humans.
    A human's wait counts as idle time, so do the other agents' moves in a sequential
    iteration."""
    total = 0.0
    for human in record.agents("human"):
        for it in record.iterations:
            busy = sum(m.duration for m in it.moves if m.agent == human and m.progress != 0)
            if it.order == "simultaneous":
                busy = max((m.duration for m in it.moves if m.agent == human and m.progress != 0), default=0.0)
            total += max(it.time - busy, 0.0)
    return float(total)


def human_effort(record: GameRecord) -> float:
    """Human effort (Table S1, "effort or force"), counted as the actions the human performs:
    human moves with G != 0 (a wait costs no effort)."""
    return float(sum(1 for m in record.moves if m.kind == "human" and m.progress != 0))


@dataclass(frozen=True)
class ComfortRange:
    """An ISO 11226-style posture evaluation of one joint angle (degrees): inside ``comfort``
    the posture is *acceptable* (discomfort 0); beyond ``limit`` it is *not recommended*
    (discomfort 1); in between, *acceptable with time limits*, the discomfort grows linearly.

    The default is the gutter example of Sec. 3: tilting the gutter outside [-20, 20] degrees
    "is getting painful" and the task constraint bounds the angles to [-30, 30] degrees."""

    low: float = -20.0
    high: float = 20.0
    limit_low: float = -30.0
    limit_high: float = 30.0

    def __post_init__(self) -> None:
        values = (self.limit_low, self.low, self.high, self.limit_high)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise InvalidGameError(f"comfort range bounds must be finite numbers of degrees, got {values}")
        if not (self.limit_low <= self.low < self.high <= self.limit_high):
            raise InvalidGameError(
                f"comfort range must satisfy limit_low <= low < high <= limit_high, got {values}"
            )


ISO_GUTTER_COMFORT = ComfortRange()


def posture_discomfort(angle: float, comfort: ComfortRange = ISO_GUTTER_COMFORT) -> float:
    """Discomfort in [0, 1] of holding ``angle`` degrees (Sec. 3, ISO 11226 after Delleman and
    Dul 2007): 0 inside the comfort range, 1 at or beyond the limit, linear in between."""
    a = float(angle)
    if math.isnan(a):
        raise InvalidGameError("a posture angle must be a number of degrees, got NaN")
    if comfort.low <= a <= comfort.high:
        return 0.0
    if a > comfort.high:
        span = comfort.limit_high - comfort.high
        return 1.0 if span <= 0 or a >= comfort.limit_high else (a - comfort.high) / span
    span = comfort.low - comfort.limit_low
    return 1.0 if span <= 0 or a <= comfort.limit_low else (comfort.low - a) / span


def _angle_of(move: Move) -> float | None:
    if move.value is not None:
        return float(move.value)
    try:
        return float(move.action)
    except ValueError:
        return None


def posture(record: GameRecord, comfort: ComfortRange = ISO_GUTTER_COMFORT) -> float:
    """Ergonomy or posture (Table S1; the gutter task of Sec. 3): the mean discomfort
    (:func:`posture_discomfort`) of the human's moves that carry an angle; 0 with none."""
    scores = [posture_discomfort(a, comfort) for m in record.moves if m.kind == "human" and (a := _angle_of(m)) is not None]
    return float(sum(scores) / len(scores)) if scores else 0.0


# ---------------------------------------------------------------------------------------------
# The catalogue of Table S1.

Measure = Callable[[GameRecord], float]


@dataclass(frozen=True)
class Metric:
    """A performance metric M of Table 1 / Table S1: its ``name`` (snake case), the paper's
    ``label``, the task types it is used for, its definition and, when a simulated task can
    measure it, ``measure(record) -> float``; ``better`` says whether lower or higher values
    are better. ``unit`` is the measure's unit."""

    name: str
    label: str
    task_types: tuple[str, ...]
    definition: str
    measure: Measure | None = None
    better: Literal["lower", "higher"] = "lower"
    unit: str = ""

    @property
    def measurable(self) -> bool:
        return self.measure is not None

    def __call__(self, record: GameRecord) -> float:
        if self.measure is None:
            raise InvalidGameError(
                f"metric {self.name!r} cannot be measured on a simulated task ({self.definition}); "
                "it needs a human in the loop"
            )
        return self.measure(record)


def _m(name: str, label: str, types: str, definition: str, measure: Measure | None = None,
       better: Literal["lower", "higher"] = "lower", unit: str = "") -> Metric:
    return Metric(name, label, tuple(types.split()), definition, measure, better, unit)


TIME_TO_COMPLETION = _m("time_to_completion", "Time to completion", "navigation perception manipulation common",
                        "The time needed to complete the task", time_to_completion, unit="s")
HUMAN_ERRORS = _m("number_of_human_errors", "Number of human errors", "management manipulation common",
                  "The number of times the human cannot identify the situation with awareness",
                  number_of_human_errors, unit="actions")
ROBOT_ERRORS = _m("number_of_robot_errors", "Number of robot errors", "management manipulation common",
                  "The number of times the robot is misinterpreting human desires", number_of_robot_errors, unit="actions")
NUMBER_OF_ACTIONS = _m("number_of_actions", "Number of actions", "management manipulation common",
                       "The number of actions needed to accomplish the task from the human and the robot",
                       number_of_actions, unit="actions")
EFFORT = _m("effort", "Effort or force", "manipulation",
            "The physical effort (or force) that the human must provide to perform the manipulation; "
            "measured here as the number of actions the human performs", human_effort, unit="actions")
POSTURE = _m("posture", "Ergonomy or posture", "navigation manipulation",
             "Human ergonomy or posture; measured here as the ISO 11226-style discomfort of the "
             "human's gutter angle (0 inside [-20, 20] degrees, 1 beyond 30 degrees, Sec. 3)", posture, unit="discomfort in [0, 1]")
HUMAN_IDLE_TIME = _m("human_idle_time", "Human idle time", "common",
                     "The time the human spends not acting on the task (waiting for the others or passing); "
                     "a common HRC fluency measure", human_idle_time, unit="s")

CATALOGUE: dict[str, Metric] = {m.name: m for m in (
    TIME_TO_COMPLETION, HUMAN_ERRORS, ROBOT_ERRORS, NUMBER_OF_ACTIONS, EFFORT, POSTURE, HUMAN_IDLE_TIME,
    _m("failure_rate", "Failure rate", "navigation", "Percentage of navigation tasks completion failure"),
    _m("accuracy", "Accuracy", "navigation perception", "The accuracy of the navigation", better="higher"),
    _m("rapidity", "Rapidity", "navigation manipulation",
       "The time needed by the robot to adapt itself to the human or vice-versa", unit="s"),
    _m("velocity", "Velocity", "perception manipulation",
       "The speed of the perception of the robot / of the robot doing the manipulation", better="higher"),
    _m("fluency", "Fluency", "perception", "The fluency of the perception", better="higher"),
    _m("effectiveness", "Effectiveness", "perception common",
       "Percentage of the success of the robot's perception; the percentage of the mission that was "
       "accomplished with the designed autonomy", better="higher", unit="%"),
    _m("number_of_errors", "Number of errors", "perception", "The number of failures in the robot's perception"),
    _m("time_delivery", "Time delivery", "management",
       "The time needed to deliver the request from the robot to the human", unit="s"),
    _m("time_request", "Time request", "management",
       "The time needed by the human (operator) to notice the request", unit="s"),
    _m("trust", "Trust", "management social", "Trust of the human in the robot", better="higher"),
    _m("cognitive_load", "Cognitive load", "management manipulation common",
       "The workload required for the human to adapt to the robot"),
    _m("positional_accuracy", "Positional accuracy", "manipulation",
       "The accuracy of the position reached by the robot", better="higher"),
    _m("positional_repeatability", "Positional repeatability", "manipulation",
       "The repeatability of the robot to reach the same position", better="higher"),
    _m("dexterity", "Dexterity", "manipulation", "The robot's dexterity in doing the manipulation", better="higher"),
    _m("persuasiveness", "Persuasiveness", "social",
       "The ability of the robot to persuade the human about something", better="higher"),
    _m("engagement", "Engagement in social characteristics", "social",
       "Engagement in social characteristics such as emotion, dialogue, personality: the robot's acquisition "
       "time for capturing human attention and the duration of holding human interest", better="higher"),
    _m("compliance", "Compliance", "social",
       "The compliance of the robot in appearance, adherence to norms, etc.", better="higher"),
    _m("self_awareness", "Self-awareness", "common", "The robot knows its accuracy", better="higher"),
    _m("autonomy", "Autonomy", "common", "The robot autonomy", better="higher"),
)}


def get_metric(name: str) -> Metric:
    """The catalogue's metric called ``name``; UnknownNameError lists the known names."""
    try:
        return CATALOGUE[name]
    except (KeyError, TypeError):
        raise UnknownNameError(f"unknown metric {name!r}; expected one of {', '.join(sorted(CATALOGUE))}") from None


def register_metric(metric: Metric) -> None:
    """Add a user's own metric to the catalogue (a task-specific one, say)."""
    if not isinstance(metric, Metric):
        raise InvalidGameError(f"register_metric expects a Metric, got {type(metric).__name__}")
    CATALOGUE[metric.name] = metric


def metrics_for(task_type: str) -> tuple[Metric, ...]:
    """The metrics Table S1 lists for a task type."""
    if task_type not in TASK_TYPES:
        raise UnknownNameError(f"unknown task type {task_type!r}; expected one of {', '.join(TASK_TYPES)}")
    return tuple(m for m in CATALOGUE.values() if task_type in m.task_types)


def measure_all(record: GameRecord, names: Iterable[str] | None = None) -> dict[str, float]:
    """Every measurable metric (or the named ones) of a played game."""
    chosen = [get_metric(n) for n in names] if names is not None else [m for m in CATALOGUE.values() if m.measurable]
    return {m.name: m(record) for m in chosen}


# ---------------------------------------------------------------------------------------------
# Reward rules {R} usable in a MetricSet (Eq. 7).


@dataclass(frozen=True)
class ConstantReward:
    """R = ``value`` for every action (C1 of Sec. 5.2 is R = 1)."""

    value: float = 1.0

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return float(self.value)


@dataclass(frozen=True)
class PostureComfortReward:
    """The reward of the posture metric (Sec. 3): ``R = 1 - 2 d`` for every agent, d the
    discomfort (:func:`posture_discomfort`) of the posture the profile imposes on the human
    agents (the worst one when there are several). A comfortable posture is worth 1, a
    not-recommended one -1; the term is shared by the team, as the gutter is.

    The angle of an action is ``angles[name]`` when ``angles`` is given, else the action's
    name read as a number of degrees."""

    angles: Mapping[str, float] = field(default_factory=dict)
    comfort: ComfortRange = ISO_GUTTER_COMFORT

    def angle(self, action: str) -> float:
        if action in self.angles:
            return float(self.angles[action])
        try:
            return float(action)
        except ValueError:
            raise InvalidGameError(
                f"the posture rule needs the angle of action {action!r}: give it in 'angles' or name the action by its angle"
            ) from None

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        humans = [i for i, a in enumerate(iteration.agents) if a.kind == "human"]
        if not humans:
            return 1.0
        worst = max(posture_discomfort(self.angle(profile.actions[i]), self.comfort) for i in humans)
        return 1.0 - 2.0 * worst


RuleFactory = Callable[..., Any]


class FasterAgentYields:
    """Eq. 13 (C2, time to completion): R_{i,a} = -1 if G_{i,a} > 0 and another agent i' did
    a' with G_{i',a'} = 1 and t_{i',a'} < t_{i,a}; else 1. The slower agent is penalised for
    acting when the faster one did the good action."""

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        if progress[agent] <= 0:
            return 1.0
        mine = iteration.duration(agent, profile.actions[agent])
        for other, g in enumerate(progress):
            if other != agent and g == 1 and iteration.duration(other, profile.actions[other]) < mine:
                return -1.0
        return 1.0


class ExpectedTimeRule:
    """Eq. 14 (C3, time to completion considering human errors): Eq. 13's penalty applies only
    when t_C2 < t_C1 (Eq. 15: C2 is expected to be faster for this human); otherwise R = 1, as
    in C1. A tie goes to C1. The iteration must provide the quantities ``t_C1`` and ``t_C2``.

    Eq. 14 as printed drops Eq. 13's ``t_{i',a'} < t_{i,a}``; keeping it makes C3's utilities
    exactly C2's when C2 is selected ("we select between C1 and C2", Sec. 5.4) and changes no
    robot choice."""

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        if iteration.quantity("t_C2") < iteration.quantity("t_C1"):
            return FasterAgentYields().reward(profile, agent, progress, iteration)
        return 1.0


def _faster_agent_yields() -> Any:
    return FasterAgentYields()


def _expected_time() -> Any:
    return ExpectedTimeRule()


def _posture_comfort(angles: Mapping[str, float] | None = None, comfort: Iterable[float] | None = None) -> PostureComfortReward:
    bounds = ComfortRange(*comfort) if comfort is not None else ISO_GUTTER_COMFORT
    return PostureComfortReward(dict(angles or {}), bounds)


@dataclass(frozen=True)
class RuleSpec:
    """A named reward rule: its factory, its parameters (name -> description), the equation it
    implements and the named quantities of the iteration it reads."""

    name: str
    factory: RuleFactory
    parameters: Mapping[str, str]
    description: str
    quantities: tuple[str, ...] = ()


REWARD_RULES: dict[str, RuleSpec] = {
    "constant": RuleSpec("constant", ConstantReward, {"value": "the reward of every action (default 1)"},
                         "R = value (C1 of Sec. 5.2: R = 1)"),
    "faster-agent-yields": RuleSpec("faster-agent-yields", _faster_agent_yields, {},
                                    "Eq. 13: R = -1 for the slower agent acting when a faster one did a good action"),
    "expected-time": RuleSpec("expected-time", _expected_time, {},
                              "Eq. 14: Eq. 13 when t_C2 < t_C1 (Eq. 15), else R = 1; needs the quantities t_C1, t_C2",
                              ("t_C1", "t_C2")),
    "posture-comfort": RuleSpec("posture-comfort", _posture_comfort,
                                {"angles": "action name -> angle in degrees (default: the name is the angle)",
                                 "comfort": "[low, high, limit_low, limit_high] in degrees (default [-20, 20, -30, 30])"},
                                "Sec. 3 posture: R = 1 - 2 d, d the human's ISO 11226-style discomfort"),
}


def reward_rule(name: str, **parameters: Any) -> Any:
    """Build the reward rule called ``name`` with its parameters."""
    try:
        spec = REWARD_RULES[name]
    except (KeyError, TypeError):
        raise UnknownNameError(f"unknown reward rule {name!r}; expected one of {', '.join(sorted(REWARD_RULES))}") from None
    unknown = set(parameters) - set(spec.parameters)
    if unknown:
        allowed = ", ".join(spec.parameters) or "none"
        raise InvalidGameError(f"reward rule {name!r} has no parameter {', '.join(sorted(unknown))}; allowed: {allowed}")
    try:
        return spec.factory(**parameters)
    except HrcoptError:
        raise
    except (TypeError, ValueError) as exc:
        raise InvalidGameError(f"reward rule {name!r}: bad parameters {parameters}: {exc}") from None


def register_reward_rule(spec: RuleSpec) -> None:
    """Make a reward rule available by name (in scenario files too)."""
    REWARD_RULES[spec.name] = spec


__all__ = [
    "CATALOGUE", "REWARD_RULES", "TASK_TYPES", "ComfortRange", "ConstantReward", "GameRecord", "ISO_GUTTER_COMFORT",
    "IterationRecord", "Metric", "Move", "POSTURE", "PostureComfortReward", "RuleSpec", "assembly_record",
    "get_metric", "human_effort", "human_idle_time", "measure_all", "metrics_for", "number_of_actions",
    "number_of_human_errors", "number_of_robot_errors", "posture", "posture_discomfort", "register_metric",
    "register_reward_rule", "reward_rule", "time_to_completion",
]

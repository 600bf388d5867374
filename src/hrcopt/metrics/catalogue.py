"""The catalogue of performance metrics {M} (Table 1 and Table S1 of the paper).

:data:`CATALOGUE` holds one :class:`Metric` per metric of Table S1: its name, the task types it
is used for (navigation, perception, management, manipulation, social, common) and the paper's
definition. A metric that can be measured on a played task carries a ``measure`` function over a
:class:`~hrcopt.core.records.GameRecord` (the moves actually played, which the turn loop of any
task records); the others (trust, cognitive load, persuasiveness...) need a human in the loop and
have ``measure = None``. ``get_metric(name)`` returns one, ``register_metric`` adds a user's own.
A task may declare metrics of its own (a scenario file's ``[metrics.NAME]`` tables, any task's
``declared_metrics`` mapping): wherever a metric is named for a task (``get_metric(name, task)``,
``parse_weights``, ``stage_weights``) the task's own come first, then the catalogue.
The measurable metrics that add up over iterations (``Metric.additive``; the catalogue's are
:data:`ADDITIVE_METRICS`) are the stage costs a planning robot can minimise (the Bellman method,
Eq. 8).

The posture metric of the gutter-and-ball task (Sec. 3) is ``"posture"``: the mean ISO
11226-style discomfort of the human's gutter angles (:func:`posture_discomfort` scores one
angle); it reads the angle of a move from :attr:`Move.value` or from an action name that is a
number of degrees.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

from hrcopt.core.records import GameRecord, IterationRecord, Move
from hrcopt.core.registry import Registry
from hrcopt.core.utility import weight_eps
from hrcopt.errors import InvalidGameError, UnknownNameError

TaskType = Literal["navigation", "perception", "management", "manipulation", "social", "common"]
TASK_TYPES: tuple[str, ...] = ("navigation", "perception", "management", "manipulation", "social", "common")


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
    are better. ``unit`` is the measure's unit. ``additive``: the value of a game is the sum of
    the values of its iterations, so that the metric can be a stage cost of Eq. 8 (a planning
    robot's objective); ``not_additive`` says why a metric is not (shown when it is refused).
    ``largest``: the value of a game is the largest of its iterations' values (a scenario file's
    ``over_iterations = "max"``): measured by the Monte Carlo and, exactly, by the chain's
    probabilities of reaching each value (:mod:`hrcopt.sim.exact`), never a stage cost."""

    name: str
    label: str
    task_types: tuple[str, ...]
    definition: str
    measure: Measure | None = None
    better: Literal["lower", "higher"] = "lower"
    unit: str = ""
    additive: bool = False
    not_additive: str = ""
    largest: bool = False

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


#: Measurable metrics of the catalogue whose value over a game is the sum of their values over its
#: iterations: only those can be the stage costs of a planning robot (the Bellman method, Eq. 8).
ADDITIVE_METRICS = (
    "time_to_completion",
    "number_of_human_errors",
    "number_of_robot_errors",
    "number_of_actions",
    "effort",
    "human_idle_time",
)


def _m(name: str, label: str, types: str, definition: str, measure: Measure | None = None,
       better: Literal["lower", "higher"] = "lower", unit: str = "") -> Metric:
    why = "" if name in ADDITIVE_METRICS else (
        "the mean over the game's moves" if name == "posture" else "it cannot be measured on a simulated task")
    return Metric(name, label, tuple(types.split()), definition, measure, better, unit, name in ADDITIVE_METRICS, why)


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

CATALOGUE: Registry[Metric] = Registry("metric", Metric, {m.name: m for m in (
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
)})


def declared_metrics(task: Any = None) -> Mapping[str, Metric]:
    """The metrics ``task`` declares itself (its ``declared_metrics``; none for most tasks)."""
    return getattr(task, "declared_metrics", None) or {}


def get_metric(name: str, task: Any = None) -> Metric:
    """The metric called ``name``: the task's own first (:func:`declared_metrics`), then the
    catalogue's; UnknownNameError lists the known names."""
    own = declared_metrics(task)
    if name in own:
        return own[name]
    if own and name not in CATALOGUE:
        raise UnknownNameError(f"unknown metric {name!r}; expected one of {', '.join([*own, *CATALOGUE])}")
    return CATALOGUE[name]


def register_metric(metric: Metric, replace: bool = False) -> None:
    """Add a user's own metric to the catalogue (a task-specific one, say); a name already taken needs ``replace=True``."""
    CATALOGUE.register(metric, replace=replace)


def metrics_for(task_type: str) -> tuple[Metric, ...]:
    """The metrics Table S1 lists for a task type."""
    if task_type not in TASK_TYPES:
        raise UnknownNameError(f"unknown task type {task_type!r}; expected one of {', '.join(TASK_TYPES)}")
    return tuple(m for m in CATALOGUE.values() if task_type in m.task_types)


def measure_all(record: GameRecord, names: Iterable[str] | None = None, task: Any = None) -> dict[str, float]:
    """Every measurable metric (or the named ones) of a played game, the task's own included."""
    if names is None:
        known = {**CATALOGUE, **declared_metrics(task)}
        return {m.name: m(record) for m in known.values() if m.measurable}
    return {m.name: m(record) for m in (get_metric(n, task) for n in names)}

#: Short names accepted wherever a metric is named (the command line's ``--weights``).
METRIC_ALIASES = {"time": "time_to_completion", "human_errors": "number_of_human_errors",
                  "errors": "number_of_human_errors", "robot_errors": "number_of_robot_errors",
                  "actions": "number_of_actions", "idle_time": "human_idle_time"}


def metric_name(name: str, task: Any = None) -> str:
    """The name of a metric given by its name or a short alias (``time``): one of the task's own
    metrics or of the catalogue."""
    resolved = name if name in declared_metrics(task) else METRIC_ALIASES.get(name, name)
    get_metric(resolved, task)
    return resolved


def parse_weights(text: str | Iterable[str], task: Any = None) -> dict[str, float]:
    """``"time=1,effort=0.5"`` (or a list of ``metric=eps``) -> {metric name: eps}, each
    eps a number in [0, 1] (Eq. 7's weights); a metric is the task's own or the catalogue's."""
    items = [p for chunk in ([text] if isinstance(text, str) else list(text)) for p in str(chunk).split(",") if p.strip()]
    if not items:
        raise InvalidGameError(f"weights are written metric=eps,metric=eps (e.g. time=1,effort=0.5), got {text!r}")
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InvalidGameError(f"a weight is written metric=eps (e.g. time=1), got {item.strip()!r}")
        out[metric_name(name.strip(), task)] = weight_eps(value.strip(), f"metric {name.strip()!r}")
    return out


def additive_metrics(task: Any = None) -> tuple[str, ...]:
    """The names of the metrics a planning robot can minimise for ``task``: the task's own
    additive metrics, then the catalogue's."""
    names = dict.fromkeys([*declared_metrics(task), *CATALOGUE])
    return tuple(n for n in names if (m := get_metric(n, task)).additive and m.measurable)


def stage_weights(weights: Mapping[str, float], what: str = "the metric set", task: Any = None) -> dict[str, float]:
    """The weights of a planning robot's objective (Eq. 8 with costs): every metric (the task's
    own or the catalogue's) must be measurable and additive over iterations, at least one
    weight > 0."""
    clean: dict[str, float] = {}
    for name, eps in weights.items():
        m = metric_name(name, task)
        metric = get_metric(m, task)
        if not (metric.additive and metric.measurable):
            why = metric.not_additive or "it is not declared additive"
            raise UnknownNameError(
                f"{what}: metric {m!r} is not a sum over iterations ({why}), so a planning robot cannot minimise it; "
                f"expected one of {', '.join(additive_metrics(task))}"
            )
        clean[m] = clean.get(m, 0.0) + weight_eps(eps, f"{what}: metric {name!r}")
    if not any(v > 0 for v in clean.values()):
        raise InvalidGameError(f"{what} names no metric with a weight > 0 to minimise (got {dict(weights) or 'none'}); "
                               "give one, e.g. with_weights(time_to_completion=1)")
    return clean


def iteration_cost(record: IterationRecord, weights: Mapping[str, float], task: Any = None) -> float:
    """sum_m eps_m M_m of one iteration's moves (the stage cost of Eq. 8); a metric is the
    task's own or the catalogue's."""
    game = GameRecord((record,))
    return float(sum(eps * get_metric(name, task)(game) for name, eps in weights.items() if eps))

"""The robot's decision for the study and the decision service: d_{M,S} of the assembly task
(:func:`hrcopt.tasks.assembly.robot`), one :class:`~hrcopt.tasks.assembly.AssemblyRobot` per
(metric set, durations, human model), built once and then a look-up (the iteration is the same
every turn, Sec. 5.1.2). The robots are kept per metric-set *object*, not per name: a setting
names its case, and the robot is the one of the set registered under that name now (after
``register_metric_set(..., replace=True)``, the new set's)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hrcopt.core.memo import BoundedCache
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidProbabilityError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.metrics import get_metric_set
from hrcopt.tasks.assembly import STUDY_SET, AssemblyRobot, Durations, RobotDecision, parse_durations, robot

#: The real experiment's accounting (Sec. 5.3, Table 3): t_h = 20 s, t_r = 60 s, a robot wait 20 s.
PAPER_STUDY_DURATIONS = Durations((20.0, 0.0, 20.0), (60.0, 20.0, 60.0))


@dataclass(frozen=True)
class RobotSetting:
    """What the robot's decision depends on: the metric set (by its registered name: C1, C2, C3
    or a user's), the durations and, for a metric set that reads quantities (C3), the model."""

    case: str = STUDY_SET
    durations: Durations = PAPER_STUDY_DURATIONS
    model: HumanModel | None = None

    def __post_init__(self) -> None:
        metrics = get_metric_set(self.case)
        object.__setattr__(self, "case", metrics.name)
        if metrics.quantities and self.model is None:
            names = ", ".join(q.name for q in metrics.quantities)
            raise InvalidProbabilityError(f"metric set {metrics.name} reads {names} (Eq. 15), computed from the human model: "
                                          "give I1 and I2 (probabilities in [0, 1], I1 + I2 <= 1)")
        robot_for(metrics, self.durations, self.model)

    @classmethod
    def build(cls, case: str, human: Sequence[float] | str | float | None = None, robot_times: Sequence[float] | str | float | None = None,
              i1: float | None = None, i2: float | None = None) -> RobotSetting:
        durations = Durations(PAPER_STUDY_DURATIONS.human if human is None else parse_durations(human, "human"),
                              PAPER_STUDY_DURATIONS.robot if robot_times is None else parse_durations(robot_times, "robot"))
        if (i1 is None) != (i2 is None):
            raise InvalidProbabilityError(f"the human model needs both I1 and I2, got I1={i1!r}, I2={i2!r}")
        return cls(case, durations, None if i1 is None else HumanModel(i1, i2))

    @property
    def robot(self) -> AssemblyRobot:
        """The robot of the metric set registered as :attr:`case` now."""
        return robot_for(get_metric_set(self.case), self.durations, self.model)

    def decide(self, human_action: str) -> RobotDecision:
        return self.robot.decide(human_action)


#: The robots of :func:`robot_for`, per (metric set, durations, human model): values all three.
_ROBOTS = BoundedCache(4096)


def robot_for(metrics: MetricSet, durations: Durations, model: HumanModel | None) -> AssemblyRobot:
    """The cached robot of ``metrics`` for the durations (g, w, b) / (g, w, c) and the human
    model. Bad values raise the library's own errors (and are not cached)."""
    key = (metrics, durations, model)
    found = _ROBOTS.get(key)
    if found is None:
        found = robot(metrics, durations, model)
        found.decide("g")  # build the reaction table now, so that a bad setting fails here
        _ROBOTS.put(key, found)
    return found


def decide(case: str, human_action: str, human: Sequence[float] | None = None, robot_times: Sequence[float] | None = None,
           i1: float | None = None, i2: float | None = None) -> RobotDecision:
    """The robot's action after ``human_action`` (Eq. 6 with the human's move given): the
    decision the robot controller asks ``POST /v1/decide`` for."""
    durations = Durations(tuple(PAPER_STUDY_DURATIONS.human if human is None else human),
                          tuple(PAPER_STUDY_DURATIONS.robot if robot_times is None else robot_times))
    if (i1 is None) != (i2 is None):
        raise InvalidProbabilityError(f"the human model needs both I1 and I2, got I1={i1!r}, I2={i2!r}")
    return robot_for(get_metric_set(case), durations, None if i1 is None else HumanModel(i1, i2)).decide(human_action)

"""The paper's robot for the assembly task, and the replay of a recorded session (Table 3).

The robot reacts to the human's action by d_{M,S} (default: PIEF + subgame-perfect Nash, i.e.
the best response of Eq. 9 to the observed human action, Sec. 5.1.5) on the utilities of a
metric set: C1 (Sec. 5.2), C2 (Eq. 13), C3 (Eq. 14, 15: it reads t_C1 and t_C2, which the
robot computes from the human model) or any other. It decides as the framework's robot
(:class:`~hrcopt.tasks.decisions.FrameworkRobot`, the one robot type of the library, which
the service, the study and the robot loop ask too) in the task's initial state: the iteration
is the same every turn (Sec. 5.1.2), so its decision after each human action is made once and
kept.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any
from dataclasses import dataclass, field
from functools import cached_property

from hrcopt.core.decision import DecisionFunction
from hrcopt.core.memo import BoundedCache
from hrcopt.core.task import by_agent, play_task, replay as replaying
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.metrics import get_metric_set
from hrcopt.tasks.assembly.human import HumanModel
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, Durations
from hrcopt.tasks.assembly.task import AssemblyTask, check_cubes
from hrcopt.tasks.decisions import PAPER_DECISION, FrameworkRobot


@dataclass(frozen=True)
class RobotDecision:
    """The robot's answer to one human action: its action, the utility U (Eq. 12) of each
    robot action, the quantities its metric set read (t_C1, t_C2 of Eq. 15 for C3) and, when
    several legal actions were equally good, the tie (the rule and each tied action's U:
    :attr:`hrcopt.tasks.decisions.Decision.tie`)."""

    case: str
    human_action: str
    robot_action: str
    utilities: dict[str, float]
    quantities: dict[str, float] = field(default_factory=dict)
    tie: dict[str, Any] | None = None

    @property
    def t_c1(self) -> float | None:
        """t_C1 of Eq. 15, when the metric set read it."""
        return self.quantities.get("t_C1")

    @property
    def t_c2(self) -> float | None:
        """t_C2 of Eq. 15, when the metric set read it."""
        return self.quantities.get("t_C2")


@dataclass(frozen=True, eq=False)
class AssemblyRobot:
    """The robot of ``task`` deciding by ``decision`` under ``case`` (a MetricSet), with the
    human ``model`` (I1, I2) when the metric set reads quantities (C3): the puzzle's view of
    :attr:`framework`, the framework's robot, which makes every decision
    (:meth:`~hrcopt.tasks.decisions.FrameworkRobot.decision_after`)."""

    task: AssemblyTask
    case: MetricSet
    model: HumanModel | None = None
    decision: DecisionFunction = PAPER_DECISION

    def __post_init__(self) -> None:
        # What a robot keeps is set here or memoised by hand in __dict__, not by cached_property:
        # a robot for each new human model (the service's, the adaptive robot's) is built often,
        # and a first cached_property access costs a lock.
        humans = {"human": self.model} if self.model is not None else {}
        #: The framework's robot it is (FrameworkRobot), a chooser for the turn loop.
        object.__setattr__(self, "framework", FrameworkRobot(self.case, self.decision, humans))
        object.__setattr__(self, "_decided", {})  # the decisions made so far, by human action
        if self.case.quantities or self.decision.plans_ahead:
            self.iteration  # noqa: B018 - a metric set that needs the human model fails here, not at the first turn

    @property
    def iteration(self) -> Iteration:
        """The iteration (Sec. 5.1.2: the same every turn), with the quantities of the case."""
        found = self.__dict__.get("_iteration")
        if found is None:
            found = self.__dict__["_iteration"] = self.framework.iteration(self.task.initial_state())
        return found

    @property
    def quantities(self) -> dict[str, float]:
        """The quantities the case reads (t_C1 and t_C2 of Eq. 15 for C3; none for C1, C2)."""
        if not self.case.quantities and "_iteration" not in self.__dict__:
            return {}
        return dict(self.iteration.quantities)

    @cached_property
    def game(self):  # noqa: ANN201 - a GameTree or NormalFormGame, whatever the method builds
        return self.decision.game(self.iteration, self.case)

    @property
    def reactions(self) -> dict[str, str]:
        """The reaction table: human action -> robot action."""
        return {h: self.decide(h).robot_action for h in HUMAN_ACTIONS}

    def decide(self, human_action: str) -> RobotDecision:
        """The robot's decision after the human's action (Eq. 6 with the human's move given)."""
        found = self._decided.get(human_action)
        if found is None:
            if human_action not in HUMAN_ACTIONS:
                raise UnknownActionError(f"unknown human action {human_action!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
            # the iteration is the same every turn (Sec. 5.1.2); without quantities to read and
            # with the human seen, the model does not enter it (see FrameworkRobot.decision_after)
            iteration = self.__dict__.get("_iteration") or self.task.iteration()
            d = self.framework.decision_after(self.task.initial_state(), {"human": human_action}, iteration)
            found = self._decided[human_action] = RobotDecision(self.case.name, human_action, d.action, d.utilities, d.quantities,
                                                                        d.tie)
        return found


def robot(case: str | MetricSet, durations: Durations | None = None, model: HumanModel | None = None,
          decision: DecisionFunction = PAPER_DECISION, cubes: int = 4) -> AssemblyRobot:
    """The assembly robot for a metric set, given by name ('C1', 'C2', 'C3' or any registered
    one) or as a MetricSet. Robots of the same durations and puzzle share one task object."""
    durations = durations or Durations()
    key = (durations, check_cubes(cubes))
    task = _TASKS.get(key)
    if task is None:
        task = _TASKS.put(key, AssemblyTask(durations, cubes))
    return AssemblyRobot(task, get_metric_set(case), model, decision)


_TASKS = BoundedCache(256)


@dataclass(frozen=True)
class PlayedIteration:
    """One row of Table 3: the human action, the robot reaction (None when the human's action
    completed the puzzle) and the iteration time."""

    human: str
    robot: str | None
    time: float


def replay(agent: AssemblyRobot, human_actions: Iterable[str], cubes: int | None = None) -> list[PlayedIteration]:
    """Play a given human sequence against the robot (Table 3). With ``cubes`` the game stops as
    soon as the puzzle is complete and the sequence must complete it; without, the sequence is
    a whole recorded session: the puzzle is the size that the sequence completes exactly with
    its last action."""
    actions = list(human_actions)
    for a in actions:
        if a not in HUMAN_ACTIONS:
            raise UnknownActionError(f"unknown human action {a!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
    if not actions:
        raise InvalidGameError("the human sequence is empty; expected at least one action")
    if cubes is not None:
        played = _replay(agent, actions, cubes)
        if played is None:
            raise InvalidGameError(f"the human sequence {''.join(actions)!r} does not complete a {cubes}-cube puzzle")
        return played
    for n in range(1, 2 * len(actions) + 1):
        played = _replay(agent, actions, n)
        if played is not None and len(played) == len(actions):
            return played
    raise InvalidGameError(f"the human sequence {''.join(actions)!r} does not end with the puzzle complete for any size")


def _replay(agent: AssemblyRobot, actions: list[str], cubes: int) -> list[PlayedIteration] | None:
    task = agent.task.with_cubes(cubes)
    try:
        played = play_task(task, by_agent({"human": replaying({"human": actions}), "robot": agent.framework}),
                           max_iterations=len(actions))
    except InvalidGameError:
        return None
    rows = []
    for it in played.record.iterations:
        robot_move = it.moves[1].action if len(it.moves) > 1 else None
        rows.append(PlayedIteration(it.moves[0].action, robot_move, it.time))
    return rows

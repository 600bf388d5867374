"""The assembly task of Sec. 5 with more than two agents: two humans and one robot build the
puzzle, acting in sequence each iteration (human 1, human 2, then the robot).

The paper's formalization is written for n agents (Eq. 2-7); only the task constraint needs a
word for a team. Table 2 generalises as :class:`TeamConstraint`: a human's g, w, b are worth
1, 0, -1 as before; the robot's g makes the task regress, and its c makes it progress, when
*a* human of the iteration did a bad action b (there is a wrong cube on the board), and the
other way round otherwise; its w is 0. With one human this is exactly Table 2.

The rewards are the framework's own: C1 (R = 1) and C2 (Eq. 13, which already speaks of "an
agent i' " among any number). The robot decides by the same d_{M,S} as in the two-agent task
(PIEF + subgame-perfect Nash, Sec. 4): backward induction on the iteration's tree, now
3 x 3 x 3 = 27 leaves, given the two humans' observed actions.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

from hrcopt.core import Action, ActionProfile, Agent, DecisionFunction, Iteration, MetricSet
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.tasks.assembly import (
    HUMAN_DESCRIPTIONS,
    PAPER_DECISION,
    ROBOT_ACTIONS,
    ROBOT_DESCRIPTIONS,
    Board,
    Durations,
    get_case,
)

HUMANS = ("human1", "human2")


class TeamConstraint:
    """Table 2 for several humans and one robot acting last: humans g 1, w 0, b -1; robot
    w 0, g -1 if some human of the iteration did b else 1, c 1 if some human did b else -1."""

    HUMAN = {"g": 1.0, "w": 0.0, "b": -1.0}

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        action = profile.actions[agent]
        if profile.agents[agent] != "robot":
            return self.HUMAN[action]
        wrong = any(a == "b" for a in profile.actions[:agent])
        if action == "w":
            return 0.0
        if action == "g":
            return -1.0 if wrong else 1.0
        return 1.0 if wrong else -1.0


@dataclass(frozen=True)
class TeamTask:
    """Two humans (each with its durations g, w, b) and a robot (g, w, c)."""

    human_durations: tuple[tuple[float, float, float], tuple[float, float, float]] = ((20.0, 0.0, 20.0), (20.0, 0.0, 20.0))
    robot_durations: tuple[float, float, float] = (60.0, 0.0, 60.0)

    def __post_init__(self) -> None:
        if len(self.human_durations) != len(HUMANS):
            raise InvalidGameError(f"the team task has {len(HUMANS)} humans; got durations for {len(self.human_durations)}")
        checked = tuple(Durations(h, self.robot_durations) for h in self.human_durations)
        object.__setattr__(self, "human_durations", tuple(d.human for d in checked))
        object.__setattr__(self, "robot_durations", checked[0].robot)

    @property
    def iteration_time(self) -> float:
        """t of Eq. 12: the nominal iteration, every agent doing its good action."""
        return sum(h[0] for h in self.human_durations) + self.robot_durations[0]

    def agents(self) -> tuple[Agent, ...]:
        humans = tuple(
            Agent(name, "human", tuple(Action(a, t, HUMAN_DESCRIPTIONS[a]) for a, t in zip(HUMAN_ACTIONS, times)))
            for name, times in zip(HUMANS, self.human_durations)
        )
        robot = Agent("robot", "robot", tuple(Action(a, t, ROBOT_DESCRIPTIONS[a]) for a, t in zip(ROBOT_ACTIONS, self.robot_durations)))
        return humans + (robot,)

    def iteration(self, models: Mapping[str, HumanModel] | None = None) -> Iteration:
        """Human 1, human 2, robot in sequence; with ``models`` the humans are chance nodes."""
        behaviour = {name: m.probabilities for name, m in (models or {}).items()}
        return Iteration(self.agents(), TeamConstraint(), self.iteration_time, "sequential", {}, behaviour)

    def duration(self, agent: str, action: str) -> float:
        for a in self.agents():
            if a.name == agent:
                return a.action(action).duration
        raise InvalidGameError(f"no agent {agent!r} in the team; agents are {', '.join(HUMANS)}, robot")


@dataclass(frozen=True)
class TeamRobot:
    """The robot of the team: its reaction to every pair of human actions by d_{M,S} on the
    27-leaf tree (the same DecisionFunction as the two-agent task)."""

    task: TeamTask = field(default_factory=TeamTask)
    case: MetricSet = field(default_factory=lambda: get_case("C1"))
    decision: DecisionFunction = PAPER_DECISION

    @cached_property
    def game(self):  # noqa: ANN201 - whatever the method builds (a GameTree for PIEF)
        return self.decision.game(self.task.iteration(), self.case)

    @cached_property
    def reactions(self) -> dict[tuple[str, str], str]:
        """(human 1's action, human 2's action) -> the robot's action."""
        out = {}
        for a1 in HUMAN_ACTIONS:
            for a2 in HUMAN_ACTIONS:
                solution = self.decision.strategy.solve(self.game, {"human1": a1, "human2": a2})
                out[(a1, a2)] = solution.profile["robot"]
        return out

    def decide(self, human1: str, human2: str) -> str:
        try:
            return self.reactions[(human1, human2)]
        except KeyError:
            raise UnknownActionError(
                f"unknown human actions ({human1!r}, {human2!r}); expected each one of {', '.join(HUMAN_ACTIONS)}"
            ) from None


def team_robot(case: str | MetricSet = "C1", task: TeamTask | None = None, decision: DecisionFunction = PAPER_DECISION) -> TeamRobot:
    """The team's robot for a case name ('C1', 'C2') or any MetricSet. (C3 needs Eq. 15 for a
    team, which a scenario file can state with ``expected_time_per_unit``.)"""
    metrics = get_case(case) if isinstance(case, str) else case
    return TeamRobot(task or TeamTask(), metrics, decision)


@dataclass(frozen=True)
class TeamIteration:
    """One played iteration: the humans' actions, the robot's (None if the puzzle was finished
    before its turn) and the time it took."""

    humans: tuple[str, ...]
    robot: str | None
    time: float


def replay_team(robot: TeamRobot, turns: Iterable[tuple[str, str]], cubes: int) -> list[TeamIteration]:
    """Play the humans' given actions, turn by turn, with the robot reacting; the game stops as
    soon as the puzzle is complete (even in the middle of an iteration)."""
    if not isinstance(cubes, int) or cubes < 1:
        raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
    board = Board(cubes)
    rows: list[TeamIteration] = []
    for k, turn in enumerate(turns):
        turn = tuple(turn)
        if len(turn) != len(HUMANS):
            raise InvalidGameError(f"turn {k} must give {len(HUMANS)} human actions, got {turn!r}")
        played: list[str] = []
        time = 0.0
        for name, action in zip(HUMANS, turn):
            if action not in HUMAN_ACTIONS:
                raise UnknownActionError(f"unknown human action {action!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
            board = board.after_human(action)
            played.append(action)
            time += robot.task.duration(name, action)
            if board.complete:
                rows.append(TeamIteration(tuple(played), None, time))
                return rows
        r = robot.decide(*turn)
        board = board.after_robot(r)
        rows.append(TeamIteration(tuple(played), r, time + robot.task.duration("robot", r)))
        if board.complete:
            return rows
    raise InvalidGameError(f"the turns ended with {board.placed} of {cubes} cubes placed")


__all__ = ["HUMANS", "TeamConstraint", "TeamIteration", "TeamRobot", "TeamTask", "replay_team", "team_robot"]

"""The assembly task of Sec. 5 (Camelot Jr.): a human and a robot build an N-cube puzzle.

* Actions (Eq. 10, 11): the human does good ``g``, waits ``w`` or does a bad action ``b``; the
  robot does good ``g``, waits ``w`` or corrects ``c``.
* Constraints {G} (Table 2): :class:`AssemblyConstraint`.
* Utility (Eq. 12): ``U = (1/t_a) G R t``, t the iteration time t_h,g + t_r,g (Figure 4: 80 s).
* Rewards: C1 (Sec. 5.2, R = 1), C2 (Eq. 13, :class:`FasterAgentYields`), C3 (Eq. 14,
  :class:`ExpectedTimeRule`, with t_C1 and t_C2 of Eq. 15, :func:`time_per_cube`).
* The robot reacts to the human's action by Nash best response (Sec. 5.1.5): the decision
  function d_{pief,spe} on the iteration's tree, given the human's action.

The task never changes from C1 to C2 to C3: only the :class:`~hrcopt.core.MetricSet` does.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from hrcopt.core import (
    Action,
    ActionProfile,
    Agent,
    DecisionFunction,
    Iteration,
    MetricSet,
    WeightedReward,
)
from hrcopt.core.agents import check_duration
from hrcopt.errors import InvalidDurationError, InvalidGameError, UnknownActionError, UnknownNameError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.metrics import ExpectedTimeRule, FasterAgentYields
from hrcopt.methods import ExtensiveForm
from hrcopt.strategies import SubgamePerfect

ROBOT_ACTIONS = ("g", "w", "c")
HUMAN_DESCRIPTIONS = {
    "g": "grasp a free cube and release it at the right place",
    "w": "wait: do nothing and pass the turn",
    "b": "grasp a free cube and release it at a wrong place (an error)",
}
ROBOT_DESCRIPTIONS = {
    "g": "place a free cube at its right place",
    "w": "wait: do nothing and pass the turn",
    "c": "correct: remove the cube from the wrong place",
}


def parse_durations(value: str | float | Sequence[float], who: str) -> tuple[float, float, float]:
    """Durations of an agent's three actions. One number t means (t, 0, t): the good and the
    bad/correct actions take t, a wait 0 s (the paper's simulations); three numbers give the
    g, w, b (human) or g, w, c (robot) durations."""
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
    elif isinstance(value, (int, float)):
        parts = [value]
    else:
        parts = list(value)
    if len(parts) == 1:
        t = check_duration(parts[0], f"{who} time")
        return (t, 0.0, t)
    if len(parts) != 3:
        names = "g,w,b" if who == "human" else "g,w,c"
        raise InvalidDurationError(f"{who} time must be one number or three ({names}), got {value!r}")
    names = HUMAN_ACTIONS if who == "human" else ROBOT_ACTIONS
    return tuple(check_duration(p, f"{who} time of {n!r}") for p, n in zip(parts, names))  # type: ignore[return-value]


@dataclass(frozen=True)
class Durations:
    """t_{A_h} = (g, w, b) and t_{A_r} = (g, w, c) in seconds."""

    human: tuple[float, float, float] = (15.0, 0.0, 15.0)
    robot: tuple[float, float, float] = (45.0, 0.0, 45.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "human", parse_durations(tuple(self.human), "human"))
        object.__setattr__(self, "robot", parse_durations(tuple(self.robot), "robot"))
        for who, times, names in (("human", self.human, HUMAN_ACTIONS), ("robot", self.robot, ROBOT_ACTIONS)):
            for name, t in zip(names, times):
                if name != "w" and t <= 0:
                    raise InvalidDurationError(f"{who} time of {name!r} must be > 0 s (Eq. 12 divides by it), got {t:g}")

    @classmethod
    def from_ratio(cls, ratio: float, human_time: float = 15.0) -> Durations:
        """The simulations' durations (Sec. 5.4.3): t_h = {15, 0, 15}, t_r = {15k, 0, 15k}."""
        k = check_duration(ratio, "ratio t_r/t_h")
        if k <= 0:
            raise InvalidDurationError(f"ratio t_r/t_h must be > 0, got {ratio!r}")
        return cls((human_time, 0.0, human_time), (human_time * k, 0.0, human_time * k))

    def human_time(self, action: str) -> float:
        return self.human[_index(HUMAN_ACTIONS, action, "human")]

    def robot_time(self, action: str) -> float:
        return self.robot[_index(ROBOT_ACTIONS, action, "robot")]


def _index(names: tuple[str, ...], action: str, who: str) -> int:
    try:
        return names.index(action)
    except ValueError:
        raise UnknownActionError(f"unknown {who} action {action!r}; expected one of {', '.join(names)}") from None


class AssemblyConstraint:
    """Table 2: G of each action. Human: g 1, w 0, b -1. Robot: g 1 unless the human did b
    (then -1), w 0, c 1 if the human did b (else -1). With several humans (Sec. 5.1.2 lifts to
    more agents), the robot's g and c look at the last human action before it."""

    HUMAN = {"g": 1.0, "w": 0.0, "b": -1.0}

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        action = profile.actions[agent]
        if agent == 0 or profile.agents[agent].startswith("human"):
            return self.HUMAN[action]
        previous = profile.actions[agent - 1]
        if action == "w":
            return 0.0
        if action == "g":
            return -1.0 if previous == "b" else 1.0
        return 1.0 if previous == "b" else -1.0


C1 = MetricSet("C1", (), "state of the art (Sec. 5.2): no performance metric, R = 1")
C2 = MetricSet(
    "C2",
    (WeightedReward(("time_to_completion",), FasterAgentYields()),),
    "time to completion (Eq. 13): the slower agent does not interfere with a well-doing human",
)
C3 = MetricSet(
    "C3",
    (WeightedReward(("time_to_completion", "human_errors"), ExpectedTimeRule()),),
    "time to completion considering the probability of human errors (Eq. 14, 15)",
)
CASES = {"C1": C1, "C2": C2, "C3": C3}


def get_case(name: str) -> MetricSet:
    try:
        return CASES[name.upper()] if isinstance(name, str) else name
    except KeyError:
        raise UnknownNameError(f"unknown case {name!r}; expected one of {', '.join(CASES)}") from None


Reactions = Mapping[str, str]


def cubes_placed(human: str, robot: str | None) -> int:
    """N_c of Eq. 15: cubes correctly placed by the human's action and the robot's reaction."""
    return int(human == "g") + int(robot == "g")


def time_per_cube(reactions: Reactions, durations: Durations, model: HumanModel) -> float:
    """Eq. 15: t_C = sum_a' P(a') (t_h[a'] + t_r[r(a')]) / sum_a' P(a') N_c(a', r(a')), for the
    robot reaction table r, rounded to 4 decimals as in the authors' code."""
    p = model.probabilities
    time = sum(p[a] * (durations.human_time(a) + durations.robot_time(reactions[a])) for a in HUMAN_ACTIONS)
    cubes = sum(p[a] * cubes_placed(a, reactions[a]) for a in HUMAN_ACTIONS)
    if cubes <= 0:
        return float("inf")
    return round(time / cubes, 4)


@dataclass(frozen=True)
class AssemblyTask:
    """The task T of Sec. 5.1 with its durations; ``iteration()`` is one turn's situation."""

    durations: Durations = field(default_factory=Durations)

    @property
    def iteration_time(self) -> float:
        """t of Eq. 12: t_h + t_r, the nominal (good-action) durations (Figure 4: 20 + 60 = 80 s)."""
        return self.durations.human[0] + self.durations.robot[0]

    def agents(self) -> tuple[Agent, Agent]:
        human = Agent("human", "human", tuple(Action(a, t, HUMAN_DESCRIPTIONS[a]) for a, t in zip(HUMAN_ACTIONS, self.durations.human)))
        robot = Agent("robot", "robot", tuple(Action(a, t, ROBOT_DESCRIPTIONS[a]) for a, t in zip(ROBOT_ACTIONS, self.durations.robot)))
        return human, robot

    def iteration(self, quantities: Mapping[str, float] | None = None, model: HumanModel | None = None) -> Iteration:
        """The iteration: human then robot (sequential), Table 2, t; with ``model`` the human
        is a chance node of probabilities (I1, I2, I3)."""
        behaviour = {"human": model.probabilities} if model is not None else {}
        return Iteration(self.agents(), AssemblyConstraint(), self.iteration_time, "sequential", dict(quantities or {}), behaviour)


PAPER_DECISION = DecisionFunction(ExtensiveForm(), SubgamePerfect())


@dataclass(frozen=True)
class RobotDecision:
    """The robot's answer to one human action: its action, the utility of each robot action,
    and for C3 the t_C1 and t_C2 of Eq. 15."""

    case: str
    human_action: str
    robot_action: str
    utilities: dict[str, float]
    t_c1: float | None = None
    t_c2: float | None = None


@dataclass(frozen=True)
class AssemblyRobot:
    """A robot that reacts to the human by d_{M,S} (default: PIEF + subgame-perfect Nash, i.e.
    the best response of Eq. 9 to the observed human action) on the utilities of ``case``.

    The iteration is the same every turn (Sec. 5.1.2), so the reaction to each human action is
    computed once and a decision is a look-up."""

    task: AssemblyTask
    case: MetricSet
    model: HumanModel | None = None
    decision: DecisionFunction = PAPER_DECISION

    def __post_init__(self) -> None:
        if self.case.name == "C3" and self.model is None:
            raise InvalidGameError("case C3 needs the human model (I1, I2) to compute t_C1 and t_C2 (Eq. 15)")

    @cached_property
    def quantities(self) -> dict[str, float]:
        """t_C1 and t_C2 (Eq. 15) from the C1 and C2 reaction tables the framework produces."""
        if self.model is None:
            return {}
        c1 = AssemblyRobot(self.task, C1, decision=self.decision).reactions
        c2 = AssemblyRobot(self.task, C2, decision=self.decision).reactions
        return {"t_C1": time_per_cube(c1, self.task.durations, self.model), "t_C2": time_per_cube(c2, self.task.durations, self.model)}

    @cached_property
    def iteration(self) -> Iteration:
        return self.task.iteration(self.quantities)

    @cached_property
    def game(self):  # noqa: ANN201 - a GameTree or NormalFormGame, whatever the method builds
        return self.decision.game(self.iteration, self.case)

    @cached_property
    def _decisions(self) -> dict[str, RobotDecision]:
        out = {}
        for h in HUMAN_ACTIONS:
            solution = self.decision.strategy.solve(self.game, {"human": h})
            utilities = {r: self.decision.utility.action_utilities(self.iteration, self.case, (h, r))[1] for r in ROBOT_ACTIONS}
            out[h] = RobotDecision(
                self.case.name, h, solution.profile["robot"], utilities, self.quantities.get("t_C1"), self.quantities.get("t_C2")
            )
        return out

    @property
    def reactions(self) -> dict[str, str]:
        """The reaction table: human action -> robot action."""
        return {h: d.robot_action for h, d in self._decisions.items()}

    def decide(self, human_action: str) -> RobotDecision:
        """The robot's decision after the human's action (Eq. 6 with the human's move given)."""
        try:
            return self._decisions[human_action]
        except KeyError:
            raise UnknownActionError(f"unknown human action {human_action!r}; expected one of {', '.join(HUMAN_ACTIONS)}") from None


def robot(case: str | MetricSet, durations: Durations | None = None, model: HumanModel | None = None,
          decision: DecisionFunction = PAPER_DECISION) -> AssemblyRobot:
    """The assembly robot for a case name ('C1', 'C2', 'C3') or any MetricSet."""
    metrics = get_case(case) if isinstance(case, str) else case
    return AssemblyRobot(AssemblyTask(durations or Durations()), metrics, model, decision)


@dataclass(frozen=True)
class Board:
    """The puzzle's state: correctly placed cubes and whether a wrong cube is on the board."""

    cubes: int
    placed: int = 0
    wrong: bool = False

    @property
    def complete(self) -> bool:
        return self.placed == self.cubes and not self.wrong

    def after_human(self, action: str) -> Board:
        """g places a cube, w changes nothing, b leaves a wrong cube on the board."""
        if action == "g":
            return Board(self.cubes, min(self.placed + 1, self.cubes - int(self.wrong)), self.wrong)
        if action == "b":
            return Board(self.cubes, self.placed, True)
        return self

    def after_robot(self, action: str) -> Board:
        """g places a cube, w changes nothing, c removes the wrong cube (or, with none, a good
        one: the regression of Table 2)."""
        if action == "g":
            return Board(self.cubes, min(self.placed + 1, self.cubes - int(self.wrong)), self.wrong)
        if action == "c":
            return Board(self.cubes, self.placed, False) if self.wrong else Board(self.cubes, max(self.placed - 1, 0), False)
        return self


@dataclass(frozen=True)
class PlayedIteration:
    """One row of Table 3: the human action, the robot reaction (None when the human's action
    completed the puzzle) and the iteration time."""

    human: str
    robot: str | None
    time: float


def replay(agent: AssemblyRobot, human_actions: Iterable[str], cubes: int | None = None) -> list[PlayedIteration]:
    """Play a given human sequence against the robot (Table 3). With ``cubes`` the game stops as
    soon as the puzzle is complete; without, the sequence is a whole recorded session: it is
    used up, and its last action, if good, completes the puzzle (the robot does not react)."""
    actions = list(human_actions)
    for a in actions:
        if a not in HUMAN_ACTIONS:
            raise UnknownActionError(f"unknown human action {a!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
    if not actions:
        raise InvalidGameError("the human sequence is empty; expected at least one action")
    if cubes is not None and (not isinstance(cubes, int) or cubes < 1):
        raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
    board = Board(cubes if cubes is not None else len(actions) * 2)
    rows: list[PlayedIteration] = []
    durations = agent.task.durations
    for k, h in enumerate(actions):
        board = board.after_human(h)
        last = k == len(actions) - 1
        if board.complete or (cubes is None and last and h == "g"):
            rows.append(PlayedIteration(h, None, durations.human_time(h)))
            return rows
        r = agent.decide(h).robot_action
        board = board.after_robot(r)
        rows.append(PlayedIteration(h, r, durations.human_time(h) + durations.robot_time(r)))
        if board.complete:
            return rows
    if cubes is not None:
        raise InvalidGameError(
            f"the human sequence ended after {len(actions)} actions with {board.placed} of {cubes} cubes placed"
        )
    return rows

"""The rules of the assembly task (Sec. 5.1), written once: the actions (Eq. 10, 11), their
durations, and the task constraint {G} of Table 2.

* Human actions {A_h} = {g, w, b}: place a free cube at its right place, wait, place one at a
  wrong place (an error).
* Robot actions {A_r} = {g, w, c}: place a cube at its right place, wait, correct (remove the
  wrong cube).
* Table 2 (:class:`AssemblyConstraint`): human g 1, w 0, b -1; robot w 0, g 1 unless a human
  of the iteration did b (then -1), c 1 if a human of the iteration did b (else -1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hrcopt.core.agents import Action, Agent, check_duration, durations_or_none
from hrcopt.core.memo import BoundedCache
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidDurationError, UnknownActionError
HUMAN_ACTIONS = ("g", "w", "b")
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
#: The paper's metric sets of the task (Sec. 5.2), in its order: C1, the state of the art every
#: robot is compared with (Eq. 16, 17); C2 (Eq. 13), the robot of the user study (Sec. 5.3); C3
#: (Eq. 14, 15), which plans on the human model.
PAPER_METRIC_SETS = ("C1", "C2", "C3")
REFERENCE_SET, STUDY_SET, MODEL_SET = PAPER_METRIC_SETS
#: N_c of Eq. 15: a good action places one cube.
UNITS = {"g": 1.0}


def parse_durations(value: str | float | Sequence[float], who: str) -> tuple[float, float, float]:
    """Durations of an agent's three actions. One number t means (t, 0, t): the good and the
    bad/correct actions take t, a wait 0 s (the paper's simulations); three numbers give the
    g, w, b (human) or g, w, c (robot) durations."""
    if type(value) is tuple and len(value) == 3:  # the common case: three numbers, checked at once
        times = durations_or_none(value)
        if times is not None:
            return times  # type: ignore[return-value]
    if isinstance(value, str):
        parts: list = [p.strip() for p in value.split(",")]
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
    """t_{A_h} = (g, w, b) and t_{A_r} = (g, w, c) in seconds, each given as
    :func:`parse_durations` reads it: three numbers, one number t for (t, 0, t), or a string
    such as ``"20,0,20"``."""

    human: tuple[float, float, float] = (15.0, 0.0, 15.0)
    robot: tuple[float, float, float] = (45.0, 0.0, 45.0)

    def __post_init__(self) -> None:
        d = self.__dict__  # a frozen dataclass's own attributes, set once here
        human = d["human"] = parse_durations(self.human, "human")
        robot = d["robot"] = parse_durations(self.robot, "robot")
        if not (human[0] > 0 and human[2] > 0 and robot[0] > 0 and robot[2] > 0):  # g and b, g and c: all but w
            for who, times, names in (("human", human, HUMAN_ACTIONS), ("robot", robot, ROBOT_ACTIONS)):
                for name, t in zip(names, times):
                    if name != "w" and t <= 0:
                        raise InvalidDurationError(f"{who} time of {name!r} must be > 0 s (Eq. 12 divides by it), got {t:g}")
        d["_hash"] = hash((human, robot))

    def __hash__(self) -> int:  # computed once: durations key the caches of robots and tables
        return self._hash  # type: ignore[attr-defined]

    @classmethod
    def from_ratio(cls, ratio: float, human_time: float = 15.0) -> Durations:
        """The simulations' durations (Sec. 5.4.3): t_h = {15, 0, 15}, t_r = {15k, 0, 15k}."""
        k = check_duration(ratio, "ratio t_r/t_h")
        if k <= 0:
            raise InvalidDurationError(f"ratio t_r/t_h must be > 0, got {ratio!r}")
        return cls((human_time, 0.0, human_time), (human_time * k, 0.0, human_time * k))

    def with_passes(self, human: float | None = None, robot: float | None = None) -> Durations:
        """The same durations with the human's and/or the robot's wait set to the given seconds
        (Sec. 5.4: 0 s; the real experiment of Sec. 5.3: Nao takes 20 s to say it passes)."""
        h, r = list(self.human), list(self.robot)
        if human is not None:
            h[1] = check_duration(human, "human pass time")
        if robot is not None:
            r[1] = check_duration(robot, "robot pass time")
        return Durations(tuple(h), tuple(r))

    def human_time(self, action: str) -> float:
        return self.human[_index(HUMAN_ACTIONS, action, "human")]

    def robot_time(self, action: str) -> float:
        return self.robot[_index(ROBOT_ACTIONS, action, "robot")]

    def human_actions(self) -> tuple[Action, ...]:
        """{A_h} (Eq. 10) with these durations."""
        return self.human_agent().actions

    def robot_actions(self) -> tuple[Action, ...]:
        """{A_r} (Eq. 11) with these durations."""
        return self.robot_agent().actions

    def human_agent(self, name: str = "human") -> Agent:
        """The human agent, its actions {A_h} (Eq. 10) with these durations."""
        return _agent(name, "human").with_durations(self.human)

    def robot_agent(self, name: str = "robot") -> Agent:
        """The robot agent, its actions {A_r} (Eq. 11) with these durations."""
        return _agent(name, "robot").with_durations(self.robot)


_AGENTS = BoundedCache(64)


def _agent(name: str, kind: str) -> Agent:
    """The agent ``name`` of the task with its actions, descriptions and units (their durations
    the defaults': :meth:`Agent.with_durations` gives it others)."""
    found = _AGENTS.get((name, kind))
    if found is None:
        names, descriptions = (HUMAN_ACTIONS, HUMAN_DESCRIPTIONS) if kind == "human" else (ROBOT_ACTIONS, ROBOT_DESCRIPTIONS)
        found = _AGENTS.put((name, kind), Agent(name, kind, tuple(Action(a, 1.0, descriptions[a], UNITS.get(a, 0.0)) for a in names)))
    return found


def _index(names: tuple[str, ...], action: str, who: str) -> int:
    try:
        return names.index(action)
    except ValueError:
        raise UnknownActionError(f"unknown {who} action {action!r}; expected one of {', '.join(names)}") from None


@dataclass(frozen=True)
class AssemblyConstraint:
    """Table 2: G of each action. Human: g 1, w 0, b -1. Robot (the agents named in
    ``robots``): w 0; g 1 unless a human of the iteration did b before it (then -1: it builds
    on a wrong cube); c 1 if a human did b (it removes the wrong cube), else -1 (it removes a
    good one). With one human this is exactly Table 2; with several (two humans and a robot)
    the robot looks at all of them."""

    robots: tuple[str, ...] = ("robot",)

    HUMAN = {"g": 1.0, "w": 0.0, "b": -1.0}

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        names, actions, robots = profile.agents, profile.actions, self.robots
        action = actions[agent]
        if names[agent] not in robots:
            return self.HUMAN[action]
        if action == "w":
            return 0.0
        wrong = False  # a human of the iteration did b before the robot
        for k in range(agent):
            if actions[k] == "b" and names[k] not in robots:
                wrong = True
                break
        if action == "g":
            return -1.0 if wrong else 1.0
        return 1.0 if wrong else -1.0

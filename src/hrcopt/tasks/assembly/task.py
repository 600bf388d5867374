"""The assembly task of Sec. 5 (Camelot Jr.) as a task of the core protocol: the puzzle's
state and its dynamics, written once.

A :class:`Board` (the state E^k) counts the cubes correctly placed and says whether a wrong
cube is on the board. One iteration (Sec. 5.1.2, and the simulations of Sec. 5.4): the
human acts; a human g places a cube, and if that was the last one the task is complete at once
(the robot does not act); otherwise the robot reacts: its g places a cube, its c removes the
wrong cube (with none, a good one: the regression of Table 2), its w does nothing. A wrong cube
takes one of the N places, so a good cube cannot be placed while it is there and the puzzle is
complete when the N cubes are placed and no wrong cube is left.

``correction`` says when a wrong cube must go: "immediate" (the paper's robot: it corrects the
human's wrong move at once, Sec. 5.1; its only legal action on a board with a wrong cube is c)
or "deferred" (any time before completion: every action stays legal).

:class:`AssemblyTask` is the paper's human and robot; :class:`AssemblyTeamTask` two humans and
a robot, acting in sequence each iteration (the formalization is written for n agents).
"""

from __future__ import annotations

import numbers
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hrcopt.core.agents import Agent
from hrcopt.core.memo import BoundedCache
from hrcopt.core.task import state_flag, state_integer, state_values
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError, InvalidStateError, UnknownActionError, UnknownNameError
from hrcopt.tasks.assembly.rules import MODEL_SET, PAPER_METRIC_SETS, REFERENCE_SET, STUDY_SET, AssemblyConstraint, Durations, parse_durations

CORRECTIONS = ("immediate", "deferred")

#: Agents and iterations of the tasks made so far, shared by equal tasks (a robot is often built
#: for the same durations again: a new human model, a service request).
_SHARED = BoundedCache(2048)
#: The first iteration of each task type, which its iterations for other durations are derived
#: from (:meth:`Iteration.with_durations`): kept apart from :data:`_SHARED`, which new durations
#: fill, so that every iteration of a type shares one shape object (its profile table's key).
_TEMPLATES = BoundedCache(64)


def _shared(key: tuple, make):  # noqa: ANN001, ANN202
    found = _SHARED.get(key)
    return found if found is not None else _SHARED.put(key, make())


def check_cubes(cubes: object) -> int:
    """The puzzle size N: an integer >= 1."""
    if type(cubes) is int and cubes >= 1:  # the common case, without the ABC check below
        return cubes
    if isinstance(cubes, bool) or not isinstance(cubes, numbers.Integral) or int(cubes) < 1:
        raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
    return int(cubes)


def nominal_time(durations: tuple[tuple[float, float, float], ...]) -> float:
    """t of Eq. 12 from each agent's (g, w, b) or (g, w, c) durations: the nominal iteration,
    every agent doing its good action g, the first of {A_h} and {A_r} (Eq. 10, 11; Figure 4:
    t_h + t_r = 20 + 60 = 80 s)."""
    t = 0.0
    for times in durations:
        t += times[0]
    return t


@dataclass(frozen=True)
class Board:
    """The puzzle's state: ``placed`` cubes correctly placed and whether a ``wrong`` cube is on
    the board, in ``task``."""

    task: Any
    placed: int = 0
    wrong: bool = False

    @classmethod
    def empty(cls, task: Any) -> Board:
        """``Board(task)``, no cube placed and no wrong one, without the frozen dataclass's
        ``__init__`` (a task for new durations makes one, :meth:`AssemblyTask.initial_state`)."""
        board = object.__new__(cls)
        board.__dict__.update(task=task, placed=0, wrong=False)
        return board

    @property
    def cubes(self) -> int:
        return self.task.cubes

    @property
    def complete(self) -> bool:
        return self.placed == self.task.cubes and not self.wrong

    def iteration(self) -> Iteration:
        """The iteration played from this board: the same every turn (Sec. 5.1.2)."""
        return self.task.iteration_in(self)

    def legal_actions(self, agent: int) -> tuple[str, ...]:
        """Every action of the agent, but with ``correction="immediate"`` a robot facing a
        wrong cube may only correct it, and without ``last_slot_errors`` a human facing one
        empty slot (no wrong cube) may only place the last cube or pass (g, w): the one free
        cube can go only to its own slot."""
        a = self.task.agents[agent]
        if a.kind == "robot" and self.wrong and self.task.correction == "immediate":
            return ("c",)
        if a.kind == "human" and not self.task.last_slot_errors and not self.wrong and self.placed == self.task.cubes - 1:
            return tuple(x for x in a.action_names if x != "b")
        return a.action_names

    def apply(self, agent: int, action: str) -> Board:
        """The board after one agent's action: g places a cube (not beyond the places left
        free by a wrong cube), a human's b leaves a wrong cube, the robot's c removes the
        wrong cube (or, with none, a good one), w changes nothing."""
        kind = self.task.agents[agent].kind
        if action == "g":
            return Board(self.task, min(self.placed + 1, self.task.cubes - int(self.wrong)), self.wrong)
        if action == "w":
            return self
        if kind == "human" and action == "b":
            return Board(self.task, self.placed, True)
        if kind == "robot" and action == "c":
            return Board(self.task, self.placed, False) if self.wrong else Board(self.task, max(self.placed - 1, 0), False)
        raise UnknownActionError(f"unknown {kind} action {action!r} in the assembly task")

    def __repr__(self) -> str:
        return f"Board({self.placed}/{self.task.cubes}{', wrong cube' if self.wrong else ''})"


@dataclass(frozen=True)
class AssemblyTask:
    """The task T of Sec. 5.1: a human and a robot build an N-cube puzzle (``cubes``) with
    the agents' ``durations``; ``correction`` as in the module docstring.

    ``last_slot_errors``: whether the human may err (b) on the last empty slot. True is the
    model of the paper's simulations (Sec. 5.4: the human draws b on every turn); False is the
    real puzzle (Sec. 5.3), where one empty slot and one free cube leave the human g and w, the
    rule :meth:`hrcopt.study.puzzles.PuzzleBoard.human_actions` gives on a concrete board."""

    durations: Durations = field(default_factory=Durations)
    cubes: int = 4
    correction: str = "immediate"
    last_slot_errors: bool = True

    name = "assembly"
    order = "sequential"
    #: the paper's metric sets of the task and their roles (:data:`~hrcopt.tasks.assembly.rules.PAPER_METRIC_SETS`)
    paper_metric_sets = PAPER_METRIC_SETS
    reference_metric_set = REFERENCE_SET
    study_metric_set = STUDY_SET
    model_metric_set = MODEL_SET

    def __post_init__(self) -> None:
        if not isinstance(self.durations, Durations):
            raise InvalidGameError(f"durations must be a hrcopt.tasks.assembly.Durations, got {type(self.durations).__name__}")
        object.__setattr__(self, "cubes", check_cubes(self.cubes))
        if self.correction not in CORRECTIONS:
            raise UnknownNameError(f"unknown correction rule {self.correction!r}; expected one of {', '.join(CORRECTIONS)}")
        if not isinstance(self.last_slot_errors, bool):
            raise InvalidGameError(f"last_slot_errors must be true or false, got {self.last_slot_errors!r}")

    def __hash__(self) -> int:
        """Of the fields (equal tasks hash alike), computed once: the task's empty board and
        iteration are looked up by it (:meth:`iteration`). Not pickled (:meth:`__getstate__`:
        the hash of a string changes from one process to the next)."""
        found = self.__dict__.get("_hash")
        if found is None:
            found = self.__dict__["_hash"] = hash((self.durations, self.cubes, self.correction, self.last_slot_errors))
        return found

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_hash", None)
        state.pop("_initial_iteration", None)  # a weak reference
        return state

    @property
    def agents(self) -> tuple[Agent, ...]:
        return self._bare_iteration().agents

    def _agents_key(self) -> tuple:
        """What the agents depend on (tasks with equal keys share their agents and iteration)."""
        return (type(self), self.durations)

    def _make_agents(self) -> tuple[Agent, ...]:
        return (self.durations.human_agent(), self.durations.robot_agent())

    def _agent_durations(self) -> tuple[tuple[float, float, float], ...]:
        """The durations of each agent's actions, in the order of :meth:`_make_agents`."""
        return (self.durations.human, self.durations.robot)

    @property
    def metric_sets(self) -> Mapping[str, MetricSet]:
        return {}

    @property
    def behaviour(self) -> Mapping[str, Any]:
        return {}

    @property
    def iteration_time(self) -> float:
        """t of Eq. 12 (:func:`nominal_time`)."""
        return self._bare_iteration().iteration_time

    def iteration_in(self, board: Board) -> Iteration:
        return self._bare_iteration().with_state(board)

    def _bare_iteration(self) -> Iteration:
        """The task's iteration without a state: one object per agents, shared by equal tasks (its
        hash and comparisons are then immediate), kept by hand in the task's ``__dict__``, as
        :meth:`iteration` (a property without a lock). Tasks of one type with other durations
        derive theirs from the type's first one (:meth:`Iteration.with_durations`: a type's
        agents have the same names, kinds and actions whatever their durations)."""
        found = self.__dict__.get("_iteration")
        if found is None:
            found = self.__dict__["_iteration"] = _shared(("iteration", self._agents_key()), self._make_iteration)
        return found

    def _make_iteration(self) -> Iteration:
        durations = self._agent_durations()
        kind = type(self)
        template = _TEMPLATES.get(kind)  # type: ignore[arg-type] # the task's class (mypy checks its instances' __hash__ here)
        if template is not None:
            return template.with_durations(durations, nominal_time(durations))
        agents = self._make_agents()
        template = Iteration(agents, AssemblyConstraint(tuple(a.name for a in agents if a.kind == "robot")), nominal_time(durations), "sequential")
        template.shape  # noqa: B018 - made before any copy (with_state, with_durations): every iteration of the type then holds this one
        return _TEMPLATES.put(kind, template)  # type: ignore[arg-type]

    @staticmethod
    def exact_statistics(jobs: Any, error_ratio: Any, tol: float) -> Any:
        """The task's specialisation of the exact evaluator (:mod:`hrcopt.sim.exact`), for the
        batches of many assembly tasks at once: the closed form of the paper's progressive
        robots, :func:`~hrcopt.tasks.assembly.exact.table_statistics`."""
        from hrcopt.tasks.assembly.exact import table_statistics

        return table_statistics(jobs, error_ratio, tol)

    def iteration(self) -> Iteration:
        """The iteration of every turn (Sec. 5.1.2), at the empty board: one object per task
        value, shared by equal tasks (:data:`_SHARED`: a robot for each new human model asks
        it), so what it memoises (the utility table, say) serves every robot of the task. Kept
        there rather than in the task: the board holds the task, and a task holding its board
        would make each task a reference cycle, garbage only the cycle collector frees (a task
        for new durations at every call made it about a quarter of a new decision's time); the
        task keeps a weak reference to it."""
        held = self.__dict__.get("_initial_iteration")  # a weak reference: the shared cache holds it
        found = held() if held is not None else None
        if found is None:
            found = _SHARED.get(self)  # the task itself keys its iteration (the cache's other keys are tuples)
            if found is None:
                found = _SHARED.put(self, self._make_initial())
            self.__dict__["_initial_iteration"] = weakref.ref(found)
        return found

    def _make_initial(self) -> Iteration:
        """:meth:`iteration` made: from the task's iteration without a state when it has one,
        else straight from its type's first iteration (a task for new durations: one
        iteration made, not two)."""
        board = Board.empty(self)
        template = _TEMPLATES.get(type(self))  # type: ignore[arg-type] # the task's class, as in _make_iteration
        if template is None or "_iteration" in self.__dict__:
            return self.iteration_in(board)
        durations = self._agent_durations()
        return template.with_durations(durations, nominal_time(durations), board)

    def initial_state(self) -> Board:
        """The empty board, the state of :meth:`iteration` (one object per task value)."""
        return self.iteration().state

    def board(self, placed: int, wrong: bool = False) -> Board:
        """The state with ``placed`` cubes correctly placed (and a wrong cube or not)."""
        return Board(self, state_integer(placed, "placed", 0, self.cubes - int(bool(wrong))), bool(wrong))

    def state_document(self, board: Board) -> dict[str, Any]:
        """The board as plain JSON (:class:`~hrcopt.core.task.StateCodec`): ``{"placed": 1, "wrong": false}``."""
        return {"placed": board.placed, "wrong": board.wrong}

    def state_from(self, document: Mapping[str, Any]) -> Board:
        """The board a JSON object describes, ``{"placed": 1, "wrong": false}`` (a key left out:
        0 placed, no wrong cube): placed in 0..N, and below N with a wrong cube on the board
        (it takes one of the N places); with ``correction="immediate"`` no wrong cube (the robot
        removes it in the iteration it is placed: no iteration starts with one)."""
        values = state_values(document, {"placed": 0, "wrong": False}, f"task {self.name!r}")
        wrong = state_flag(values["wrong"], "wrong")
        if wrong and self.correction == "immediate":
            raise InvalidStateError('wrong must be false with correction "immediate": the robot removes a wrong cube in the '
                                    'iteration it is placed, so no iteration starts with one (got true)')
        return Board(self, state_integer(values["placed"], "placed", 0, self.cubes - int(wrong)), wrong)

    def with_cubes(self, cubes: int) -> AssemblyTask:
        from dataclasses import replace

        return replace(self, cubes=cubes)


@dataclass(frozen=True)
class AssemblyTeamTask(AssemblyTask):
    """Two humans (each with its durations g, w, b) and a robot (g, w, c) acting in sequence
    each iteration: human 1, human 2, then the robot. Table 2 for a team is
    :class:`AssemblyConstraint` (the robot looks at every human of the iteration)."""

    human_durations: tuple[tuple[float, float, float], ...] = ((20.0, 0.0, 20.0), (20.0, 0.0, 20.0))

    name = "assembly-team"

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.human_durations) != 2:
            raise InvalidGameError(f"the team task has 2 humans; got durations for {len(self.human_durations)}")
        object.__setattr__(self, "human_durations", tuple(parse_durations(tuple(h), "human") for h in self.human_durations))
        for h in self.human_durations:
            Durations(h, self.durations.robot)

    def _agents_key(self) -> tuple:
        return (type(self), self.durations, self.human_durations)

    def _make_agents(self) -> tuple[Agent, ...]:
        humans = tuple(Durations(h, self.durations.robot).human_agent(f"human{k + 1}") for k, h in enumerate(self.human_durations))
        return (*humans, self.durations.robot_agent())

    def _agent_durations(self) -> tuple[tuple[float, float, float], ...]:
        return (*self.human_durations, self.durations.robot)

"""The task protocol (Sec. 3, Eq. 1-5) and the turn loop, written once.

In the spirit of OpenSpiel's Game/State split, a :class:`Task` T holds the rules (immutable):
its agents {N} with their actions, the order in which they act within an iteration, and the
state it starts from. A :class:`State` is one position E^k of the environment {E} (Eq. 1):

* ``iteration()``: the iteration played from it (Eq. 3): the feasible actions {A}^k, the
  task constraint {G} (Table 2 for the puzzle), the durations, the utility's scale t;
* ``legal_actions(agent)``: what the agent may do now, in the middle of an iteration too
  (a robot that must correct a wrong cube at once, say);
* ``apply(agent, action)``: the state after one agent's action;
* ``complete``: whether the task is done (the puzzle built).

States are immutable and hashable, so that a finite task can be tabulated (exact evaluation,
the Bellman method). A task whose states cross a process boundary (the service's
``POST /v1/decide``, a study's records, a robot loop's JSON source) writes and reads them as
plain JSON objects (:class:`StateCodec`: :func:`write_state`, :func:`read_state`). A task may carry its own named metric sets (``metric_sets``: a scenario
file's) and the behaviour of its humans (``behaviour``), both possibly empty, and its own
d_{M,S} (``decision``, optional: a scenario file's method and strategy, the gutter's learned
values), which :func:`hrcopt.tasks.decisions.decide` uses unless told another.

:class:`Turn` is the turn loop of every consumer (simulation, exact evaluation, the study's
sessions, the robot loop, the PettingZoo environment): the agents act in the task's order,
a sequential iteration ends as soon as the task is complete (the puzzle's last cube placed by
the human: the robot does not act), and the moves played are recorded
(:class:`~hrcopt.core.records.IterationRecord`) with their durations, G and units, which the
metric catalogue measures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from hrcopt.core.agents import Agent
from hrcopt.core.checker import check_iteration, progress_problems, raise_problems
from hrcopt.core.records import GameRecord, IterationRecord, Move
from hrcopt.core.iteration import Iteration, Order
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError, InvalidStateError, UnknownActionError

MAX_ITERATIONS = 1_000_000


@runtime_checkable
class State(Hashable, Protocol):
    """E^k, one position of a task (immutable, hashable)."""

    @property
    def complete(self) -> bool: ...

    def iteration(self) -> Iteration: ...

    def legal_actions(self, agent: int) -> tuple[str, ...]: ...

    def apply(self, agent: int, action: str) -> State: ...


@runtime_checkable
class Task(Protocol):
    """T: the rules. ``agents`` in their order of play, ``order`` sequential or simultaneous,
    ``initial_state()``; ``metric_sets`` (name -> MetricSet) the task's own, looked up
    before the registry; ``behaviour`` (agent name -> a human model) its humans' default
    behaviour."""

    name: str
    order: Order

    @property
    def agents(self) -> tuple[Agent, ...]: ...

    @property
    def metric_sets(self) -> Mapping[str, MetricSet]: ...

    @property
    def behaviour(self) -> Mapping[str, Any]: ...

    def initial_state(self) -> State: ...


@runtime_checkable
class StateCodec(Protocol):
    """A task whose states are written and read as plain JSON objects: ``state_document(state)``
    the state as an object of booleans, numbers and names (one key per component of E^k: the
    puzzle's ``placed`` and ``wrong``, a scenario's ``done`` and its flags);
    ``state_from(document)`` the state it describes, equal to the one written, a key left out
    taking its value in the initial state. A document that is not one of the task's states (an
    unknown key, a value of the wrong type or out of range) is an InvalidStateError naming the
    key, the value and what was expected."""

    def state_document(self, state: Any) -> dict[str, Any]: ...

    def state_from(self, document: Mapping[str, Any]) -> State: ...


def _task_name(task: Any) -> str:
    return repr(getattr(task, "name", type(task).__name__))


def write_state(task: Any, state: State) -> dict[str, Any]:
    """``state`` of ``task`` as a plain JSON object (:class:`StateCodec`)."""
    if not isinstance(task, StateCodec):
        raise InvalidStateError(f"task {_task_name(task)} does not write its states as JSON: expected a task with "
                                "state_document and state_from (hrcopt.core.task.StateCodec)")
    return task.state_document(state)


def read_state(task: Any, document: Any) -> State:
    """The state of ``task`` that the JSON object ``document`` describes (:class:`StateCodec`):
    an InvalidStateError names what is wrong with it."""
    if not isinstance(task, StateCodec):
        raise InvalidStateError(f"task {_task_name(task)} does not read states from JSON: expected a task with "
                                "state_document and state_from (hrcopt.core.task.StateCodec); leave the state out")
    if not isinstance(document, Mapping) or not all(isinstance(k, str) for k in document):
        raise InvalidStateError(f"a state of task {_task_name(task)} is a JSON object with names as keys, got {shown(document)}")
    return task.state_from(document)


def shown(value: Any, limit: int = 60) -> str:
    """``value`` as JSON writes it (``true``, ``"x"``, ``[1, 2]``), cut after ``limit`` characters."""
    try:
        text = json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def state_values(document: Mapping[str, Any], defaults: Mapping[str, Any], what: str) -> dict[str, Any]:
    """The values of ``document``, a state of ``what`` (its task's name) whose keys are those of
    ``defaults`` (key -> its value in the initial state, used when the key is left out)."""
    unknown = [k for k in document if k not in defaults]
    if unknown:
        raise InvalidStateError(f"unknown key {shown(unknown[0])} in a state of {what}; expected {', '.join(defaults)}")
    return {k: document.get(k, default) for k, default in defaults.items()}


def state_integer(value: Any, key: str, low: int, high: int) -> int:
    """The integer ``value`` of a state's ``key``, in ``low..high``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InvalidStateError(f"{key} must be an integer in {low}..{high}, got {shown(value)}")
    return int(value)


def state_flag(value: Any, key: str) -> bool:
    """The boolean ``value`` of a state's ``key``."""
    if not isinstance(value, bool):
        raise InvalidStateError(f"{key} must be true or false, got {shown(value)}")
    return value


def state_number(value: Any, key: str, low: float = -math.inf, high: float = math.inf) -> float:
    """The finite number ``value`` of a state's ``key``, in [``low``, ``high``]."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or not low <= value <= high:
        bounds = "a finite number" if math.isinf(low) and math.isinf(high) else f"a number in [{low:g}, {high:g}]"
        raise InvalidStateError(f"{key} must be {bounds}, got {shown(value)}")
    return float(value)


@dataclass(frozen=True)
class Turn:
    """One iteration being played: its ``start`` state and ``iteration``, the ``actions``
    played so far (in the agents' order) and the current ``state``.

    ``agent`` is the index of the agent to act next (None once the iteration is over); in a
    sequential iteration an agent sees the actions before it (``given``), in a simultaneous
    one nobody sees the others' and the state changes once every agent has chosen."""

    start: State
    iteration: Iteration
    actions: tuple[str, ...] = ()
    state: Any = field(default=None)

    @classmethod
    def begin(cls, state: State) -> Turn:
        if state.complete:
            raise InvalidGameError("the task is complete: no iteration is played from this state")
        return cls(state, state.iteration(), (), state)

    @property
    def sequential(self) -> bool:
        return self.iteration.order == "sequential"

    @property
    def agent(self) -> int | None:
        """The agent to act next, None when the iteration is over."""
        k = len(self.actions)
        if k >= len(self.iteration.agents):
            return None
        if self.sequential and self.state.complete:
            return None
        return k

    @property
    def over(self) -> bool:
        return self.agent is None

    @property
    def agent_name(self) -> str:
        k = self.agent
        if k is None:
            raise InvalidGameError("the iteration is over: no agent acts")
        return self.iteration.agents[k].name

    @property
    def given(self) -> dict[str, str]:
        """The actions the next agent has observed (none in a simultaneous iteration)."""
        if not self.sequential:
            return {}
        return dict(zip(self.iteration.agent_names, self.actions))

    def legal_actions(self) -> tuple[str, ...]:
        k = self.agent
        if k is None:
            return ()
        return tuple((self.state if self.sequential else self.start).legal_actions(k))

    def play(self, action: str) -> Turn:
        """The turn after the next agent plays ``action`` (checked against its legal actions)."""
        k = self.agent
        if k is None:
            raise InvalidGameError("the iteration is over: no agent may act")
        legal = self.legal_actions()
        if action not in legal:
            who = self.iteration.agents[k]
            raise UnknownActionError(
                f"{who.kind} {who.name!r} cannot play {action!r} now; legal actions: {', '.join(legal) or 'none'}"
            )
        actions = self.actions + (action,)
        if self.sequential:
            return Turn(self.start, self.iteration, actions, self.state.apply(k, action))
        state = self.state
        if len(actions) == len(self.iteration.agents):
            for i, a in enumerate(actions):
                state = state.apply(i, a)
        return Turn(self.start, self.iteration, actions, state)

    def record(self) -> IterationRecord:
        """The moves played, with their durations, task progress G (from the iteration's
        constraint, Table 2) and units (N_c of Eq. 15). A G outside {-1, 0, 1}, or a
        progressing action (G != 0) that does not last more than 0 s (Eq. 12 divides by it),
        raises InvalidGameError listing every problem of the iteration
        (:func:`~hrcopt.core.checker.check_iteration`, the checker a scenario file passes):
        every consumer of the turn loop (the robot, ``tabulate``, the evaluators) meets it."""
        it = self.iteration
        profile = it.partial_profile(self.actions)
        moves = []
        for i, a in enumerate(self.actions):
            agent = it.agents[i]
            action = agent.action(a)
            g = float(it.constraint.task_progress(profile, i))
            problems = progress_problems(it, profile, i, g)
            if problems:
                check_iteration(it)  # every problem of the iteration, as for a file; else this move's
                raise_problems(problems)
            moves.append(Move(agent.name, agent.kind, a, action.duration, g, action.units))
        return IterationRecord(tuple(moves), it.order)


Chooser = Callable[[Turn], str]


def play_iteration(state: State, choose: Chooser) -> tuple[State, IterationRecord]:
    """Play one iteration from ``state``: each agent's action is ``choose(turn)``."""
    turn = Turn.begin(state)
    while turn.agent is not None:
        turn = turn.play(choose(turn))
    return turn.state, turn.record()


@dataclass(frozen=True)
class PlayedTask:
    """A task played to completion: the record of its iterations and the final state."""

    record: GameRecord
    state: Any

    @property
    def time(self) -> float:
        return self.record.time


def play_task(task: Task, choose: Chooser, max_iterations: int = MAX_ITERATIONS, state: State | None = None) -> PlayedTask:
    """Play ``task`` from its initial state (or ``state``) until it is complete."""
    current = task.initial_state() if state is None else state
    iterations: list[IterationRecord] = []
    while not current.complete:
        if len(iterations) >= max_iterations:
            raise InvalidGameError(f"the task was not complete after {max_iterations} iterations")
        current, record = play_iteration(current, choose)
        iterations.append(record)
    return PlayedTask(GameRecord(tuple(iterations)), current)


def by_agent(choosers: Mapping[str, Chooser]) -> Chooser:
    """One chooser from one per agent name (the humans' models and the robot's policy)."""

    def choose(turn: Turn) -> str:
        name = turn.agent_name
        try:
            chooser = choosers[name]
        except KeyError:
            raise InvalidGameError(f"no chooser for agent {name!r}; given for {', '.join(choosers) or 'none'}") from None
        return chooser(turn)

    return choose


def replay(actions: Mapping[str, Any]) -> Chooser:
    """A chooser that plays the given sequences of actions, one per agent name, in order (a
    recorded session); an agent whose sequence runs out raises InvalidGameError."""
    streams = {name: iter(list(seq)) for name, seq in actions.items()}

    def choose(turn: Turn) -> str:
        name = turn.agent_name
        try:
            return next(streams[name])
        except KeyError:
            raise InvalidGameError(f"no recorded actions for agent {name!r}") from None
        except StopIteration:
            raise InvalidGameError(f"the recorded actions of {name!r} ran out before the task was complete") from None

    return choose

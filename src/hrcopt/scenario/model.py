"""A validated scenario and the task it describes.

A :class:`Scenario` is everything Eq. 6 and Eq. 7 need (agents and actions, the constraint
{G}, the metric sets ({M}, {R}, {eps}), the method M and strategy S) and, when the file has a
``[task]`` table, a multi-turn task of the core protocol (:mod:`hrcopt.core.task`): a
:class:`ScenarioTask` whose :class:`ScenarioState` keeps the units done and named flags (a
wrong part in place, a tool at hand...), applies each action's effect, says which actions are
legal and when the task is complete. Every multi-turn capability then works on it through the
generic engine, as on the built-in puzzle:

* :meth:`Scenario.policy`: the framework's robot (:class:`~hrcopt.tasks.decisions.FrameworkRobot`,
  d_{M,S} of Eq. 6 every turn under one metric set, computing the quantities it reads, Eq. 15)
  as a policy over the task in array form;
* :meth:`Scenario.evaluate`: the exact evaluator (absorbing Markov chain: mean, std, expected
  measures, Eq. 17's error ratio), :mod:`hrcopt.sim.exact`;
* :meth:`Scenario.simulate`: the paired Monte Carlo of Sec. 5.4.4 (common random numbers),
  :mod:`hrcopt.sim.engine`;
* :meth:`Scenario.optimal`: the optimal robot by the Bellman method (Eq. 8),
  :mod:`hrcopt.sim.optimal`.

Durations, units, the iteration time t and the humans' behaviour are settable per run
(:meth:`Scenario.with_parameters` and the ``with_...`` methods): the file is validated again
with the new values, so that a sweep over a grid is as safe as the file itself.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.core.decision import FIRST, DecisionFunction, Solution, TieBreak
from hrcopt.core.task import state_flag, state_integer, state_values
from hrcopt.core.iteration import Iteration, Order
from hrcopt.core.utility import MetricSet
from hrcopt.errors import HrcoptError, InvalidGameError, InvalidStateError, ScenarioError
from hrcopt.scenario.rules import ActionEffect, Condition, NO_EFFECT, StateTest, TableConstraint, Term

#: The task is complete when every unit is done (unless the file says otherwise).
EVERY_UNIT_DONE = StateTest((Condition(Term("remaining"), "==", Term("number", value=0.0)),))
ALWAYS = StateTest(())
TIME = "time_to_completion"
ERRORS = "number_of_human_errors"


def one_line(message: str) -> str:
    """Messages are printed on one line (the command line's contract): control characters escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


@dataclass(frozen=True)
class TaskSpec:
    """The ``[task]`` table: the ``units`` to complete, the named ``flags`` the state keeps, the
    ``effects`` of the actions on the state ((agent, action) -> effect; none: no change), when
    an action is ``legal`` ((agent, action) -> test; none: always) and when the task is
    ``complete``."""

    units: int
    flags: tuple[str, ...] = ()
    effects: Mapping[tuple[str, str], ActionEffect] = field(default_factory=dict)
    legal: Mapping[tuple[str, str], StateTest] = field(default_factory=dict)
    complete: StateTest = EVERY_UNIT_DONE


@dataclass(frozen=True)
class SimulationSpec:
    """The ``[simulation]`` table: the paired Monte Carlo run of ``hrcopt run`` (Sec. 5.4.4):
    the number of games, its ``seed`` and the metric set of the baseline robot (C1 in the paper)."""

    games: int
    seed: int
    baseline: str


@dataclass(frozen=True)
class GridSpec:
    """The ``[grid]`` table: the grid study of Sec. 5.4.3 for the file's task. The ``human``
    whose behaviour is swept (default: the first human agent), over the simplex of its actions
    in steps of ``step`` (the paper's 65-point I1/I2 grid for three actions and step 0.1) or
    over the ``points`` given (action -> probability); the task's ``units`` (the puzzle's
    cubes); the ``durations`` (agent -> action -> seconds) the configurations start from and
    the ``scales`` of the robots' durations (the paper's ratios t_r/t_h); the robots'
    ``metrics`` (the last the baseline of Eq. 16 and 17) and whether the ``optimal`` robot
    (Bellman method, Eq. 8, minimum expected time) is studied too. None: the default."""

    human: str | None = None
    step: float = 0.1
    points: tuple[Mapping[str, float], ...] | None = None
    units: tuple[int, ...] | None = None
    durations: Mapping[str, Mapping[str, float]] | None = None
    scales: tuple[float, ...] = (1.0,)
    metrics: tuple[str, ...] | None = None
    optimal: bool = True


@dataclass(frozen=True)
class ScenarioState:
    """E^k of a scenario's task: the units ``done`` and the ``flags`` set."""

    task: ScenarioTask
    done: int = 0
    flags: frozenset[str] = frozenset()

    @property
    def remaining(self) -> int:
        return self.task.units - self.done

    def flag(self, name: str) -> bool:
        return name in self.flags

    @property
    def complete(self) -> bool:
        return self.task.spec.complete(self)

    def iteration(self) -> Iteration:
        return self.task.iteration_in(self)

    def legal_actions(self, agent: int) -> tuple[str, ...]:
        """The agent's actions whose ``[task.legal]`` conditions hold in this state."""
        a = self.task.agents[agent]
        legal = self.task.spec.legal
        return tuple(x for x in a.action_names if legal.get((a.name, x), ALWAYS)(self))

    def apply(self, agent: int, action: str) -> ScenarioState:
        """The state after one agent's action: its ``[task.effects]`` (units done +/-, flags
        set or cleared), the first of its cases that holds in this state."""
        a = self.task.agents[agent]
        a.action(action)
        effect = self.task.spec.effects.get((a.name, action))
        change = NO_EFFECT if effect is None else effect.effect(self)
        done, flags = change.apply(self.done, self.flags, self.task.units)
        if done == self.done and flags == self.flags:
            return self
        return ScenarioState(self.task, done, flags)

    def describe(self) -> dict[str, Any]:
        """The state as plain data: units done and every flag."""
        return {"done": self.done, **{f: f in self.flags for f in self.task.spec.flags}}

    def __repr__(self) -> str:
        flags = "".join(f", {f}" for f in self.task.spec.flags if f in self.flags)
        return f"ScenarioState(done {self.done}/{self.task.units}{flags})"


@dataclass(frozen=True, eq=False)
class ScenarioTask:
    """A scenario file's multi-turn task (the core :class:`~hrcopt.core.task.Task` protocol):
    its agents in ``order``, the constraint {G}, t of Eq. 12, the ``[task]`` table, the file's
    own ``metric_sets``, its humans' ``behaviour`` (i.i.d. action distributions, Sec. 5.4.1) and
    its ``decision`` d_{M,S} (the file's method and strategy; None: the paper's)."""

    name: str
    agents: tuple[Agent, ...]
    order: Order
    constraint: TableConstraint
    iteration_time: float
    spec: TaskSpec
    metric_sets: Mapping[str, MetricSet] = field(default_factory=dict)
    behaviour: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<scenario>"
    decision: DecisionFunction | None = None
    #: The metrics the file declares ([metrics.NAME]), by name (:func:`hrcopt.metrics.get_metric`).
    declared_metrics: Mapping[str, Any] = field(default_factory=dict)

    @property
    def units(self) -> int:
        return self.spec.units

    def initial_state(self) -> ScenarioState:
        return ScenarioState(self)

    def state(self, done: int = 0, flags: Sequence[str] = ()) -> ScenarioState:
        """The state with ``done`` units done and these flags set (checked)."""
        done = state_integer(int(done) if isinstance(done, np.integer) else done, "done", 0, self.units)
        unknown = [f for f in flags if f not in self.spec.flags]
        if unknown:
            raise InvalidStateError(f"unknown flag {unknown[0]!r}; the task's flags are {', '.join(self.spec.flags) or 'none'}")
        return ScenarioState(self, done, frozenset(flags))

    def state_document(self, state: ScenarioState) -> dict[str, Any]:
        """The state as plain JSON (:class:`~hrcopt.core.task.StateCodec`): the units done and
        every flag, ``{"done": 1, "tool_ready": true, "misaligned": false}``."""
        return state.describe()

    def state_from(self, document: Mapping[str, Any]) -> ScenarioState:
        """The state a JSON object describes: ``done`` in 0..units and each flag of
        ``[task] flags`` true or false (a key left out: 0 done, the flag not set), one that legal
        play reaches at an iteration's start or at the end (:attr:`reachable`)."""
        values = state_values(document, {"done": 0, **{f: False for f in self.spec.flags}}, f"task {self.name!r}")
        flags = frozenset(f for f in self.spec.flags if state_flag(values[f], f))
        state = ScenarioState(self, state_integer(values["done"], "done", 0, self.units), flags)
        if state not in self.reachable:
            known = sorted(self.reachable, key=lambda s: (s.complete, sorted(s.flags), s.done))
            examples = ", ".join(json.dumps(s.describe()) for s in known[:4])
            raise InvalidStateError(f"state {json.dumps(state.describe())} of task {self.name!r} is not reached by legal "
                                    f"play from its first state (at an iteration's start or at the end); expected one of "
                                    f"its {len(known)} reachable states, e.g. {examples}")
        return state

    @cached_property
    def reachable(self) -> frozenset[ScenarioState]:
        """The states legal play reaches from the first one, at an iteration's start (those of
        :attr:`table`) or at the end (the complete ones)."""
        table = self.table
        ends = (table.turns[n].state for n in table.leaves if table.next_state[n] == table.done)
        return frozenset((*table.states, *ends))

    @cached_property
    def _iteration(self) -> Iteration:
        return Iteration(self.agents, self.constraint, self.iteration_time, self.order)

    def iteration_in(self, state: ScenarioState) -> Iteration:
        """The iteration played in ``state`` (Eq. 3): the same in every state unless a
        progress case reads the state."""
        if self.constraint.reads_state:
            return Iteration(self.agents, self.constraint.bound(state), self.iteration_time, self.order, state=state)
        return replace(self._iteration, state=state)

    @cached_property
    def table(self) -> Any:
        """The task in array form (:func:`hrcopt.methods.tabular.tabulate`), made once."""
        from hrcopt.methods.tabular import tabulate

        try:
            return tabulate(self)
        except InvalidGameError as exc:
            text = str(exc)
            key = "task.legal" if "no legal action" in text else "task.complete" if "complete from the start" in text else "task"
            raise ScenarioError(one_line(f"{self.source}: {key}: expected a task that can be played from its first "
                                         f"state ({text})")) from None

    def __repr__(self) -> str:
        return f"ScenarioTask({self.name!r}, units={self.units}, flags={list(self.spec.flags)})"


@dataclass(frozen=True)
class OneIteration:
    """The state of a scenario without a ``[task]`` table: the one iteration it describes."""

    scenario: Any

    @property
    def complete(self) -> bool:
        return False

    @property
    def task(self) -> Any:
        return None

    def iteration(self) -> Iteration:
        s = self.scenario
        return Iteration(s.agents, s.constraint, s.iteration_time, s.order, state=self)

    def legal_actions(self, agent: int) -> tuple[str, ...]:
        return self.scenario.agents[agent].action_names

    def apply(self, agent: int, action: str) -> OneIteration:
        """The same state: an action played within the one iteration changes nothing it reads
        (the turn loop plays the iteration's actions on it; no second iteration follows, as
        :attr:`Scenario.task` refuses such a file)."""
        self.scenario.agents[agent].action(action)
        return self


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything Eq. 6 and 7 need, and its multi-turn task when the file
    has a ``[task]`` table (see the module docstring). ``decide()`` applies d_{M,S} in the
    first state; ``decisions()`` lists the decision after every combination of the observed
    agents' actions. Use :func:`~hrcopt.scenario.load_scenario` /
    :func:`~hrcopt.scenario.parse_scenario` to get one."""

    source: str
    name: str
    description: str
    agents: tuple[Agent, ...]
    order: Order
    iteration_time: float
    constraint: TableConstraint
    metric_sets: Mapping[str, MetricSet]
    metrics: str
    method: str
    strategy: str
    behaviour: Mapping[str, Mapping[str, float]]
    observe: tuple[str, ...]
    task_spec: TaskSpec | None = None
    simulation: SimulationSpec | None = None
    document: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    #: The reader that validated ``document`` (``parse_scenario``): ``with_parameters`` validates
    #: the changed document with it again.
    reader: Callable[[Mapping[str, Any], str], Scenario] | None = field(default=None, repr=False, compare=False)
    #: The metrics {M} the file declares (``[metrics.NAME]``, :class:`~hrcopt.scenario.rules.MoveMeasure`),
    #: by name: named for this scenario they come before the catalogue's (:func:`hrcopt.metrics.get_metric`).
    declared_metrics: Mapping[str, Any] = field(default_factory=dict)
    #: ``scenario.tie_break``: how d_{M,S} chooses among equally good actions (default: the first listed).
    tie_break: TieBreak = FIRST
    #: The ``[grid]`` table (:class:`GridSpec`): the grid study ``hrcopt study-grid`` runs by default.
    grid: GridSpec | None = None

    # -- the formalization ------------------------------------------------------------------
    def decision_function(self) -> DecisionFunction:
        """d_{M,S} (Eq. 6) with the file's method, strategy and tie-break rule."""
        from hrcopt.methods import get_method
        from hrcopt.strategies import get_strategy

        return DecisionFunction(get_method(self.method), get_strategy(self.strategy), tie_break=self.tie_break)

    def metric_set(self, name: str | MetricSet | None = None) -> MetricSet:
        """The file's metric set ``name`` (default: the one of ``scenario.metrics``), or a
        registered one (C1, C2, C3, ...), or the MetricSet given."""
        if isinstance(name, MetricSet):
            return name
        if name is None:
            return self.metric_sets[self.metrics]
        from hrcopt.metrics import get_metric_set

        try:
            return get_metric_set(name, self)
        except HrcoptError as exc:
            raise ScenarioError(one_line(f"{self.source}: metric_sets: expected a metric set of the file or a registered "
                                         f"one ({exc})")) from None

    @property
    def multi_turn(self) -> bool:
        return self.task_spec is not None

    @cached_property
    def task(self) -> ScenarioTask:
        """The multi-turn task of the ``[task]`` table (ScenarioError without one)."""
        if self.task_spec is None:
            raise ScenarioError(f"{self.source}: task: expected a [task] table (units, flags, effects of the actions) "
                                "to play the task over iterations; this file describes one iteration (hrcopt run)")
        from hrcopt.humans import ActionDistribution

        behaviour = {a: ActionDistribution(p) for a, p in self.behaviour.items()}
        return ScenarioTask(self.name, self.agents, self.order, self.constraint, self.iteration_time, self.task_spec,
                            self.metric_sets, behaviour, self.source, self.decision_function(), self.declared_metrics)

    def initial_state(self) -> Any:
        """The first state: the task's, or the one iteration of a file without ``[task]``."""
        return self.task.initial_state() if self.task_spec is not None else OneIteration(self)

    def humans(self, humans: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The humans' behaviour models: ``humans`` (agent name -> a model with
        ``action_probabilities``) over the file's ``[behaviour]``."""
        from hrcopt.humans import ActionDistribution

        out: dict[str, Any] = {a: ActionDistribution(p) for a, p in self.behaviour.items()}
        for name, model in dict(humans or {}).items():
            if name not in [a.name for a in self.agents if a.kind == "human"]:
                raise ScenarioError(f"{self.source}: behaviour: expected a human agent of the file, got {name!r}")
            out[name] = model
        return out

    def robot(self, metric_set: str | MetricSet | None = None, humans: Mapping[str, Any] | None = None) -> Any:
        """The framework's robot (:class:`~hrcopt.tasks.decisions.FrameworkRobot`): d_{M,S} of
        the file on the utilities of the metric set, with the humans' models."""
        from hrcopt.tasks.decisions import FrameworkRobot

        return FrameworkRobot(self.metric_set(metric_set), self.decision_function(), self.humans(humans))

    def iteration(self, metric_set: str | MetricSet | None = None, *, behaviour: bool = True) -> Iteration:
        """The iteration of the first state (Eq. 3): agents, order, constraint, t, the
        quantities the metric set reads (Eq. 15) and, with ``behaviour``, the humans' action
        probabilities as chance nodes."""
        iteration = self._guard(lambda: self.robot(metric_set).iteration(self.initial_state()), metric_set)
        return iteration if behaviour else replace(iteration, behaviour={})

    def quantities(self, metric_set: str | MetricSet | None = None) -> dict[str, float]:
        """The quantities the metric set's rules read (Eq. 15's expected time per unit, numbers),
        as the robot computes them in the first state."""
        return dict(self.iteration(metric_set).quantities)

    def decide(self, given: Mapping[str, str] | None = None, metric_set: str | MetricSet | None = None) -> Solution:
        """(A)_opt^k = d_{M,S}((U)_A^k) (Eq. 6) in the first state, given the observed actions."""
        return self._guard(lambda: self.robot(metric_set).solution(self.initial_state(), given), metric_set)

    def observed_profiles(self) -> list[dict[str, str]]:
        """Every combination of actions of the observed agents (one empty combination if none)."""
        agents = [a for a in self.agents if a.name in self.observe]
        return [dict(zip([a.name for a in agents], combo)) for combo in itertools.product(*(a.action_names for a in agents))]

    def decisions(self, metric_set: str | MetricSet | None = None) -> list[tuple[dict[str, str], Solution]]:
        """The decision after each combination of the observed agents' actions."""
        robot = self.robot(metric_set)
        state = self.initial_state()
        return [(given, self._guard(lambda g=given: robot.solution(state, g or None), metric_set))
                for given in self.observed_profiles()]

    def _guard(self, compute, metric_set: Any = None):  # noqa: ANN001, ANN202
        """Run ``compute``; an error of the framework is a ScenarioError naming the file."""
        try:
            return compute()
        except ScenarioError:
            raise
        except HrcoptError as exc:
            name = metric_set.name if isinstance(metric_set, MetricSet) else metric_set or self.metrics
            raise ScenarioError(one_line(f"{self.source}: metric_sets.{name}: expected a metric set that the method "
                                         f"{self.method!r} and strategy {self.strategy!r} can decide with ({exc})")) from None

    # -- per-run parameters -----------------------------------------------------------------
    def with_parameters(self, *, units: int | None = None, durations: Mapping[str, Mapping[str, float]] | None = None,
                        behaviour: Mapping[str, Mapping[str, float]] | None = None,
                        iteration_time: float | None = None) -> Scenario:
        """The same file with other ``units`` (of ``[task]``), action ``durations`` (agent ->
        action -> seconds), humans' ``behaviour`` (agent -> action -> probability) or t of
        Eq. 12, validated again as the file itself is (errors name the file and the key)."""
        if self.reader is None:
            raise ScenarioError(f"{self.source}: expected a scenario read by parse_scenario or load_scenario to change "
                                "its parameters")
        doc = copy.deepcopy(dict(self.document))
        if units is not None:
            if not isinstance(doc.get("task"), dict):
                raise ScenarioError(f"{self.source}: task.units: expected a [task] table whose units to set")
            doc["task"]["units"] = units
        for agent_name, actions in dict(durations or {}).items():
            agent = self._agent_entry(doc, agent_name, "durations")
            for action_name, seconds in dict(actions).items():
                entry = next((a for a in agent.get("actions", []) if isinstance(a, dict) and a.get("name") == action_name), None)
                if entry is None:
                    names = ", ".join(str(a.get("name")) for a in agent.get("actions", []) if isinstance(a, dict))
                    raise ScenarioError(f"{self.source}: durations.{agent_name}: expected an action of {agent_name!r} "
                                        f"({names}), got {action_name!r}")
                entry["duration"] = seconds
        for agent_name, probabilities in dict(behaviour or {}).items():
            self._agent_entry(doc, agent_name, "behaviour")
            doc.setdefault("behaviour", {})[agent_name] = dict(probabilities)
        if iteration_time is not None:
            doc["scenario"]["iteration_time"] = iteration_time
        return self.reader(doc, self.source)

    def _agent_entry(self, doc: Mapping[str, Any], name: str, key: str) -> dict[str, Any]:
        for entry in doc.get("agents", []):
            if isinstance(entry, dict) and entry.get("name") == name:
                return entry
        raise ScenarioError(f"{self.source}: {key}: expected an agent of the file ({', '.join(a.name for a in self.agents)}), "
                            f"got {name!r}")

    def with_behaviour(self, agent: str, probabilities: Mapping[str, float]) -> Scenario:
        """The same scenario with another action distribution for ``agent`` (validated)."""
        return self.with_parameters(behaviour={agent: probabilities})

    def with_units(self, units: int) -> Scenario:
        """The same task with ``units`` units to complete (the puzzle's cubes)."""
        return self.with_parameters(units=units)

    def with_durations(self, durations: Mapping[str, Mapping[str, float]], iteration_time: float | None = None) -> Scenario:
        """The same scenario with these action durations (agent -> action -> seconds) and,
        if given, another t of Eq. 12."""
        return self.with_parameters(durations=durations, iteration_time=iteration_time)

    # -- the task through the generic engine --------------------------------------------------
    def models(self, humans: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The behaviour model of every human (ScenarioError naming the one missing)."""
        models = self.humans(humans)
        for a in self.agents:
            if a.kind == "human" and a.name not in models:
                raise ScenarioError(f"{self.source}: behaviour.{a.name}: expected the action probabilities of {a.name!r} "
                                    "(the task is played against its humans' behaviour)")
        return models

    def chance_probabilities(self, humans: Mapping[str, Any] | None = None) -> np.ndarray:
        """The humans' probabilities at every chance node of the task's table."""
        models = self.models(humans)
        return self.task.table.chance_probabilities(lambda state, agent: models[agent.name].action_probabilities(state, agent))

    def policy(self, metric_set: str | MetricSet | None = None, humans: Mapping[str, Any] | None = None) -> np.ndarray:
        """The framework's robot under ``metric_set`` as a slot per decision node of the task's
        table (its decision d_{M,S} at every state and observed actions)."""
        metrics = self.metric_set(metric_set)
        robot = self.robot(metrics, self.models(humans))
        try:
            return self.task.table.policy_from(robot)
        except HrcoptError as exc:
            raise ScenarioError(one_line(f"{self.source}: metric_sets.{metrics.name}: expected decisions that are legal in "
                                         f"every state of the task ({exc})")) from None

    def start_state(self, state: Mapping[str, Any] | None = None) -> ScenarioState:
        """The state a play starts from: the first one, or the one a JSON object describes
        (``{"done": 1, "tool_ready": true}``: a key left out keeps its initial value), which legal
        play must reach and where the task is not complete."""
        if state is None:
            return self.task.initial_state()
        try:
            found = self.task.state_from(state)
        except HrcoptError as exc:
            raise ScenarioError(one_line(f"{self.source}: start: expected a state of the task ({exc})")) from None
        if found.complete:
            raise ScenarioError(f"{self.source}: start: expected a state where the task is not complete, got "
                                f"{json.dumps(found.describe())}")
        return found

    def policy_table(self, robot: str | MetricSet | None = None, humans: Mapping[str, Any] | None = None,
                     objective: Mapping[str, float] | None = None) -> Any:
        """The robot's reaction at every decision legal play reaches, as a
        :class:`~hrcopt.sim.policy.PolicyTable`: the framework's robot under the metric set
        ``robot`` (default: the file's; each action's utility, Eq. 12, and at a tie each tied
        branch's exact expected time) or, ``"optimal"``, the Bellman method's robot for
        ``objective`` (default: the time to completion; each action's expected cost to complete)."""
        from hrcopt.sim.policy import optimal_policy, robot_policy

        p = self.chance_probabilities(humans)
        if robot == "optimal":
            best = self.optimal(objective, humans)
            return self.checked(lambda: optimal_policy(best, p), ())
        metrics = self.metric_set(robot)
        self.policy(metrics, humans)  # d_{M,S} legal in every state, or the file's error
        return self.checked(lambda: robot_policy(self.task.table, self.robot(metrics, self.models(humans)), p), [metrics])

    def read_policy(self, document: Any, source: str = "the policy", name: str | None = None) -> Any:
        """A policy document (``hrcopt policy --json``, :meth:`PolicyTable.document`) as a
        robot on this file's task named ``name`` (default: the robot it names;
        :func:`hrcopt.sim.policy.read_policy`): it takes a metric set's place in
        :meth:`evaluate` and :meth:`simulate`."""
        from hrcopt.sim.policy import read_policy

        try:
            return read_policy(self.task.table, document, source, name)
        except ScenarioError:
            raise
        except HrcoptError as exc:
            raise ScenarioError(one_line(f"{self.source}: --policy: expected a policy of this task ({exc})")) from None

    def robots(self, metric_sets: Sequence[Any] | None = None, humans: Mapping[str, Any] | None = None) -> list[tuple[Any, np.ndarray]]:
        """(robot, its slot per decision node) of each metric set (by name or object; default
        the file's) or policy table (:meth:`read_policy`) given, in order."""
        from hrcopt.sim.policy import PolicyTable

        out = []
        for m in metric_sets or [self.metrics]:
            if isinstance(m, PolicyTable):
                if m.table is not self.task.table:
                    raise ScenarioError(f"{self.source}: --policy: expected a policy read on this task ({m.name!r} was read "
                                        "on another)")
                out.append((m, m.policy))
            else:
                metrics = self.metric_set(m)
                out.append((metrics, self.policy(metrics, humans)))
        return out

    def evaluate(self, metric_sets: Sequence[str | MetricSet] | None = None, humans: Mapping[str, Any] | None = None,
                 measures: Sequence[str] = (TIME, ERRORS), error_ratio: bool = True,
                 start: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The exact :class:`~hrcopt.sim.exact.Evaluation` of each metric set's robot (default:
        the file's) or policy read (:meth:`read_policy`), by name, the task played from its first
        state or from ``start`` (:meth:`start_state`)."""
        from hrcopt.sim.exact import evaluate_batch

        robots = self.robots(metric_sets, humans)
        sets = [m for m, _ in robots]
        index = self.task.table.index[self.start_state(start)]
        p = self.chance_probabilities(humans)
        policies = np.stack([policy for _, policy in robots])
        results = self.checked(lambda: evaluate_batch(self.task.table, np.repeat(p[None], len(sets), axis=0), policies,
                                                   tuple(measures), error_ratio, start=index), sets)
        return {m.name: r for m, r in zip(sets, results)}

    def simulate(self, metric_sets: Sequence[str | MetricSet] | None = None, games: int = 10_000, seed: Any = 1,
                 humans: Mapping[str, Any] | None = None, measures: Sequence[str] = (),
                 start: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The paired Monte Carlo (Sec. 5.4.4) of each metric set's robot: ``games`` games each,
        the same humans' random numbers for every robot, from the first state or from ``start``
        (:meth:`start_state`); :class:`~hrcopt.sim.engine.PlayedGames` by name."""
        from hrcopt.sim.engine import paired_games

        robots = self.robots(metric_sets, humans)
        sets = [m for m, _ in robots]
        index = self.task.table.index[self.start_state(start)]
        p = self.chance_probabilities(humans)
        policies = [policy for _, policy in robots]
        played = self.checked(lambda: paired_games(self.task.table, p, policies, games, seed, tuple(measures), start=index),
                              sets)
        return {m.name: r for m, r in zip(sets, played)}

    def optimal(self, objective: str | MetricSet | Mapping[str, float] | None = None,
                humans: Mapping[str, Any] | None = None) -> Any:
        """The optimal robot (Bellman method, Eq. 8) for ``objective`` (a metric set's weights,
        ``{metric: eps}``, default the time to completion): :class:`~hrcopt.sim.optimal.OptimalRobot`."""
        from hrcopt.sim.optimal import optimal_robot

        if isinstance(objective, str):
            objective = self.metric_set(objective)
        models = self.models(humans)
        return self.checked(lambda: optimal_robot(self.task, objective, models, self.task.table), ())

    def error_probability(self, humans: Mapping[str, Any] | None = None) -> float | None:
        """I3 of Eq. 17 for a task with one human who acts first: the probability of its actions
        whose G is negative whatever happens (no progress case); None otherwise."""
        humans_ = [k for k, a in enumerate(self.agents) if a.kind == "human"]
        if humans_ != [0]:
            return None
        human = self.agents[0]
        if any(self.constraint.cases.get((human.name, a)) for a in human.action_names):
            return None
        probabilities = self.models(humans)[human.name].action_probabilities(self.initial_state(), human)
        return float(sum(p for a, p in probabilities.items() if self.constraint.progress[(human.name, a)] < 0))

    def checked(self, compute, sets):  # noqa: ANN001, ANN202
        """Run ``compute`` over the task for the metric sets ``sets``; an error of the framework
        is a ScenarioError naming the file."""
        try:
            return compute()
        except ScenarioError:
            raise
        except HrcoptError as exc:
            names = ", ".join(m.name for m in sets) or "the optimal robot"
            raise ScenarioError(one_line(f"{self.source}: task: expected a task that {names} can complete ({exc})")) from None


__all__ = ["GridSpec", "OneIteration", "Scenario", "ScenarioState", "ScenarioTask", "SimulationSpec", "TaskSpec", "one_line"]

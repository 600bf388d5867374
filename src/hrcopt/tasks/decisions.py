"""The framework's robot for any task: every turn it decides by d_{M,S} (Eq. 6) on the iteration
of the current state, under one metric set.

The robot "chooses the action with the highest utility knowing the one chosen by the human"
(Sec. 5.1.5): the actions of the agents before it in a sequential iteration are ``given``.
With models of the humans (their behaviour, Sec. 5.4.1) it also

* computes the quantities its metric set reads (:attr:`MetricSet.quantities`: t_C1 and t_C2
  of Eq. 15 for C3), and only when the metric set reads some;
* gives the humans' agents chance nodes in the iteration's game, and lets a method that plans
  over the task (Bellman, Eq. 8) know what they will do.

Decisions are cached per iteration (the paper's iteration is the same every turn, Sec. 5.1.2,
so a robot for the puzzle solves its tree once per human action), and per state for a method
that plans ahead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hrcopt.core.decision import DecisionFunction, Solution
from hrcopt.core.memo import BoundedCache, HashedKey, snapshot, value_key
from hrcopt.core.task import Turn, read_state
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, QuantityContext
from hrcopt.errors import InvalidGameError
from hrcopt.metrics import get_metric_set
from hrcopt.methods.extensive import ExtensiveForm
from hrcopt.strategies.nash import SubgamePerfect

#: d_{M,S} of the paper (Sec. 4): perfect-information extensive form, subgame-perfect Nash.
PAPER_DECISION = DecisionFunction(ExtensiveForm(), SubgamePerfect())


@dataclass(frozen=True, eq=False)
class FrameworkRobot:
    """A robot agent deciding by ``decision`` (d_{M,S}, the paper's by default) on the
    utilities of ``metrics``; ``humans`` maps human agent names to behaviour models
    (:class:`~hrcopt.humans.HumanBehaviour`), needed when the metric set reads quantities
    (Eq. 15) or the method plans ahead. ``agent``: the name of the agent it plays (default:
    the iteration's only robot). Called with a :class:`~hrcopt.core.task.Turn`, it returns its
    action: a chooser for the turn loop.

    The robot keeps its decisions per iteration; a human model that is not a value (hashable
    with a hash of its own, e.g. a frozen dataclass) is kept as a copy made here, so changing
    the model object afterwards changes no decision of this robot."""

    metrics: MetricSet
    decision: DecisionFunction = PAPER_DECISION
    humans: Mapping[str, Any] = field(default_factory=dict)
    agent: str | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.metrics, MetricSet):
            raise InvalidGameError(f"a robot's metrics must be a MetricSet, got {type(self.metrics).__name__}")
        # a model that is not a value is the robot's own copy: its decisions are cached (see hrcopt.core.memo)
        object.__setattr__(self, "humans", {name: snapshot(model) for name, model in self.humans.items()})

    @property
    def name(self) -> str:
        return self.metrics.name

    # -- the iteration the robot decides on ----------------------------------------------------
    def position(self, iteration: Iteration) -> int:
        """The robot's index in the iteration's order."""
        if self.agent is not None:
            return iteration.index(self.agent)
        robots = iteration.robots
        if len(robots) != 1:
            raise InvalidGameError(
                f"the iteration has {len(robots)} robot agents ({', '.join(iteration.agents[i].name for i in robots) or 'none'}); "
                "give the robot's agent name"
            )
        return robots[0]

    def behaviour(self, state: Any, iteration: Iteration) -> dict[str, dict[str, float]]:
        """The action probabilities of the modelled humans in ``state``."""
        out = {}
        for a in iteration.agents:
            model = self.humans.get(a.name)
            if model is not None:
                out[a.name] = dict(model.action_probabilities(state, a))
        if len(out) == len(self.humans):
            return out
        names = iteration.agent_names
        unknown = [h for h in self.humans if h not in names]
        if unknown:
            raise InvalidGameError(f"a human model is given for {unknown[0]!r}, which is not an agent of the task "
                                   f"({', '.join(iteration.agent_names)})")
        return out

    def quantities(self, state: Any) -> dict[str, float]:
        """The quantities the metric set reads, computed for ``state`` (none if it reads none)."""
        return dict(self.iteration(state).quantities)

    def iteration(self, state: Any) -> Iteration:
        """The state's iteration with the humans' chance nodes and the quantities the metric
        set reads (Eq. 15)."""
        base = state.iteration()
        behaviour = self.behaviour(state, base)
        key = ("iteration", base, tuple((k, tuple(v.items())) for k, v in behaviour.items()))
        found = self._cache.get(key) if self._cache else None
        if found is not None:
            return found if not self.decision.plans_ahead else _with_state(found, state)
        iteration = base.with_behaviour(behaviour) if behaviour else base
        wanted = self.metrics.quantities
        if wanted:
            needing = () if behaviour else [q for q in wanted if getattr(q, "reads_behaviour", True)]
            if needing:
                names = ", ".join(q.name for q in needing)
                raise InvalidGameError(
                    f"metric set {self.metrics.name!r} reads {names} (Eq. 15), which the robot computes from the humans' "
                    "behaviour: give a human model (e.g. HumanModel(I1, I2))"
                )
            context = QuantityContext(iteration, self.position(iteration), self.decision)
            iteration = iteration.with_quantities({q.name: q.evaluate(context) for q in wanted})
        self._cache[key] = iteration
        return iteration

    # -- deciding ------------------------------------------------------------------------------
    def solution(self, state: Any, given: Mapping[str, str] | None = None) -> Solution:
        """d_{M,S}(iteration of ``state``, metrics) after the ``given`` actions, over the
        actions legal then (:func:`feasible_actions`)."""
        turn = Turn.begin(state)
        seen = dict(given or {})
        for agent in turn.iteration.agent_names if turn.sequential else ():
            if agent not in seen or turn.over:
                break
            turn = turn.play(seen[agent])
        return self.solution_in(self.iteration(state), given, state, feasible_actions(turn))

    def solution_in(self, iteration: Iteration, given: Mapping[str, str] | None = None, state: Any = None,
                    feasible: Mapping[str, tuple[str, ...]] | None = None) -> Solution:
        """d_{M,S}(``iteration``, metrics) after the ``given`` actions, ``iteration`` being
        :meth:`iteration` of ``state`` (which only a method that plans ahead looks at), over
        the ``feasible`` actions (agent -> its legal actions; :func:`feasible_actions`).

        For a method that looks at the iteration only, the observed agents' probabilities do
        not enter the decision (the subgame after their actions has no node of theirs): it is
        made on the iteration without them, which robots for every human model share."""
        plans_ahead = self.decision.plans_ahead
        items = tuple(given.items()) if given else ()
        allowed = tuple(feasible.items()) if feasible else ()
        key = ("decision", iteration, items, allowed, state if plans_ahead else None)
        found = self._cache.get(key)
        if found is None:
            seen = iteration if plans_ahead or not items else iteration.without_behaviour(given)
            found = self.decision.decide(seen, self.metrics, dict(items) or None, dict(allowed) or None)
            self._cache[key] = found
        return found

    def decide(self, turn: Turn, iteration: Iteration | None = None) -> Solution:
        """The decision for the agent to act in ``turn`` (it sees the actions before it) over
        its legal actions; ``iteration``: :meth:`iteration` of ``turn.start`` when the caller
        has it already."""
        return self.solution_in(self.iteration(turn.start) if iteration is None else iteration, turn.given, turn.start,
                                feasible_actions(turn))

    def action(self, turn: Turn, iteration: Iteration | None = None) -> str:
        """The robot's action in ``turn`` (``iteration`` as for :meth:`decide`)."""
        return self._checked_action(self.decide(turn, iteration), turn.agent_name, turn.legal_actions())

    def _checked_action(self, solution: Solution, name: str, legal: tuple[str, ...]) -> str:
        """Agent ``name``'s action in ``solution``, which must be one of its ``legal`` actions."""
        if solution.profile is None:
            raise InvalidGameError(f"the decision of {self.metrics.name!r} for {name!r} is a lottery, not an action")
        action = solution.profile[name]
        if action not in legal:
            raise InvalidGameError(
                f"d_{{M,S}} under {self.metrics.name!r} chose {action!r} for {name!r}, which is not legal now "
                f"({', '.join(legal)})"
            )
        return action

    def decision_after(self, start: Any, given: Mapping[str, str], iteration: Iteration | None = None) -> Decision:
        """The decision of the agent that acts after the ``given`` actions of the iteration
        played from state ``start`` (Eq. 6): its action, the utility of each of its actions
        and the quantities the metric set read. What the CLI, the service, the study and the
        robot loop ask a robot, in any task. ``iteration``: :meth:`iteration` of ``start``
        when the caller has it already."""
        if iteration is not None:
            pass
        elif not self.decision.plans_ahead and not self.metrics.quantities and given and all(h in given for h in self.humans):
            iteration = start.iteration()  # every modelled human is seen: their probabilities do not enter
        else:
            iteration = self.iteration(start)  # once: the humans' chance nodes and Eq. 15's quantities
        # d_{M,S} is a function of values only: the decision function, the metric set, the
        # iteration it is made on (without the observed agents' probabilities: they do not
        # enter it), the state and the actions seen. A method that does not plan ahead reads
        # the quantities through the utility table only (see Method): robots for every model
        # of an observed human whose tables are equal (every C3 robot for which Eq. 14 chose
        # C2, say) share the decision; the quantities it reports are this robot's
        items = tuple(given.items()) if given else ()
        decision = self.decision
        if decision.plans_ahead:
            key = HashedKey((decision, self.metrics, iteration, start, items))
        else:
            seen = iteration.without_behaviour(given) if items else iteration
            behaviour = tuple([(a, tuple(p.items())) for a, p in seen.behaviour.items()]) if seen.behaviour else ()
            key = HashedKey((decision, self.metrics, seen.structure, seen.iteration_time, behaviour,
                             decision.utility.utility_table(seen, self.metrics), start, items))
        found = _DECISIONS.get(key)
        if found is None:
            found = _DECISIONS.put(key, self._decision_after(iteration, start, given))
        if found.quantities == iteration.quantities:
            return found
        return Decision(found.agent, found.action, found.utilities, found.alternatives, dict(iteration.quantities),
                        found.tie_break)

    def _decision_after(self, iteration: Iteration, start: Any, given: Mapping[str, str]) -> Decision:
        turn = Turn.begin(start)
        if turn.sequential:
            k, played, legal = _after(turn, given)
        else:  # both act at once (Sec. 3): the robot decides seeing no one's action of the iteration
            if given:
                raise InvalidGameError(f"in a simultaneous iteration no agent sees the others' actions: give no actions, "
                                       f"got {dict(given)}")
            k, played = self.position(iteration), {}
            legal = tuple(start.legal_actions(k))
        acting = iteration.agents[k]
        name = acting.name
        if acting.kind != "robot":
            raise InvalidGameError(f"after {dict(given)} the {name!r} acts, a human: only a robot's action is decided")
        feasible = {name: legal} if turn.sequential else feasible_actions(turn)
        action = self._checked_action(self.solution_in(iteration, played, start, feasible), name, legal)
        utilities = _action_utilities(self, iteration, k, played, start)
        best = max(utilities[a] for a in legal)
        alternatives = tuple(a for a in legal if utilities[a] >= best - 1e-12)
        return Decision(name, action, utilities, alternatives, dict(iteration.quantities), self.decision.tie_break.label)

    __call__ = action


def _with_state(iteration: Iteration, state: Any) -> Iteration:
    return iteration.with_state(state)


@dataclass(frozen=True)
class Decision:
    """One decision of a robot agent: its ``action``, the utility (Eq. 12, under the metric
    set and the strategy) of each of its actions in the iteration, the legal actions equally
    good, the quantities its metric set read (t_C1, t_C2 of Eq. 15 for C3) and the rule that
    broke a tie (:class:`~hrcopt.core.decision.TieBreak`'s label)."""

    agent: str
    action: str
    utilities: dict[str, float]
    alternatives: tuple[str, ...]
    quantities: dict[str, float]
    tie_break: str = "first"

    @property
    def tie(self) -> dict[str, Any] | None:
        """When a tie decided the action (several legal actions equally good): the rule and
        the exact utility of each tied branch; None otherwise."""
        if len(self.alternatives) < 2:
            return None
        return {"rule": self.tie_break, "branches": {a: self.utilities[a] for a in self.alternatives}}


#: The robots of :func:`decide`, per (task, metric set, decision function, human models).
_ROBOTS = BoundedCache(1024)
#: The decisions of :meth:`FrameworkRobot.decision_after`, per (decision function, metric set,
#: iteration seen, state, actions given): values all.
_DECISIONS = BoundedCache(8192)


def decide(task: Any, metrics: MetricSet | str, given: Mapping[str, str], humans: Mapping[str, Any] | None = None,
           state: Any = None, decision: DecisionFunction | None = None) -> Decision:
    """The decision of the agent that acts after the ``given`` actions of the iteration played
    from ``state`` (default: the task's initial state), by d_{M,S} under ``metrics`` (Eq. 6; a
    MetricSet, or a metric set's name: the task's own first, then the registry's),
    with the humans' models when the metric set reads quantities: ``humans`` over the task's
    own (:attr:`~hrcopt.core.task.Task.behaviour`). ``decision``: d_{M,S} (default: the
    task's ``decision`` if it has one, a scenario file's method and strategy, else the
    paper's). The robots are cached per (task, metric set, decision function, human models);
    a model that is not a value is snapshotted first (:func:`hrcopt.core.memo.snapshot`)."""
    if isinstance(metrics, str):
        metrics = get_metric_set(metrics, task)
    humans = {name: snapshot(model) for name, model in {**task.behaviour, **(humans or {})}.items()}
    decision = decision or getattr(task, "decision", None) or PAPER_DECISION
    key = HashedKey((task, metrics, decision, tuple(sorted((k, value_key(v)) for k, v in humans.items()))))  # hashed once
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = _ROBOTS.put(key, FrameworkRobot(metrics, decision, humans))
    return robot.decision_after(task.initial_state() if state is None else state, given)


def decision_document(name: str, task: Any, metrics: MetricSet, given: Mapping[str, str],
                      humans: Mapping[str, Any] | None = None, state: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The answer of ``POST /v1/decide`` and of ``hrcopt decide --scenario``: :func:`decide` in
    the task's ``state`` as JSON (read by :func:`~hrcopt.core.task.read_state`, the task's
    one codec; None: the initial state), as a JSON object naming the task by ``name``."""
    d = decide(task, metrics, given, humans, None if state is None else read_state(task, state))
    return {"task": name, "metrics": metrics.name, "agent": d.agent, "action": d.action, "given": dict(given),
            "utilities": d.utilities, "alternatives": list(d.alternatives), "quantities": d.quantities, "tie": d.tie}


def feasible_actions(turn: Turn) -> dict[str, tuple[str, ...]]:
    """The feasible actions {A}^k (Eq. 3) d_{M,S} decides over in ``turn``: in a sequential
    iteration those legal for the agent to act, in a simultaneous one those legal in the
    iteration's state for every agent (nobody sees the others' actions); none once over."""
    if turn.sequential:
        return {turn.agent_name: turn.legal_actions()} if turn.agent is not None else {}
    return {a.name: tuple(turn.start.legal_actions(i)) for i, a in enumerate(turn.iteration.agents)}


def _after(turn: Turn, given: Mapping[str, str]) -> tuple[int, dict[str, str], tuple[str, ...]]:
    """In a sequential iteration: the agent to act after the ``given`` actions (those of the
    agents who act first, in order), the actions it sees and its legal actions."""
    for agent in turn.iteration.agent_names:
        if agent not in given:
            break
        turn = turn.play(given[agent])
    played = turn.given
    unknown = [a for a in given if a not in played]
    if unknown:
        raise InvalidGameError(f"the given actions must be those of the agents who act first, in order "
                               f"({', '.join(turn.iteration.agent_names)}); {unknown[0]!r} is not one of them")
    k = turn.agent  # the turn's properties are read once each
    if k is None:
        raise InvalidGameError(f"after {dict(given)} no agent acts in this iteration (the task is complete or every agent acted)")
    return k, played, turn.legal_actions()


def _action_utilities(robot: FrameworkRobot, iteration: Iteration, k: int, given: dict[str, str],
                      start: Any) -> dict[str, float]:
    """The utility of each action of agent ``k`` of ``iteration``, played from ``start``, after
    the ``given`` actions it sees: the solution's after the given actions and that one. When
    that action completes the iteration's profile (the agent acts last in a sequential
    iteration) and the method looks at the iteration only, the subgame is one leaf, whatever the strategy: its utilities are the profile's of Eq. 7,
    read from the utility table the decision was made on (the tree is not searched again)."""
    agents = iteration.agents
    names = agents[k].action_names
    if robot.decision.plans_ahead or k != len(agents) - 1 or iteration.order != "sequential":
        return {a: float(robot.solution_in(iteration, {**given, agents[k].name: a}, start).utilities[k]) for a in names}
    seen = iteration.without_behaviour(given) if given else iteration
    table = robot.decision.utility.utility_table(seen, robot.metrics)
    row = 0  # the profile's index in itertools.product order (ProfileTable)
    for agent in agents[:k]:
        row = row * len(agent.action_names) + agent.action_names.index(given[agent.name])
    row *= len(names)
    return {a: float(table[row + j][k]) for j, a in enumerate(names)}


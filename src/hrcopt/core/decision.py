"""The decision function d_{M,S} (Eq. 6): (A)_opt^k = d_{M,S}((U)_A^k), and the protocols of
its parts.

* A :class:`Method` M models the iteration as a game: ``build(iteration, metrics, utility)``
  (a perfect-information tree, a normal-form game, the Bellman model of the whole task).
* A :class:`Strategy` S chooses actions in that game: ``solve(game, given) -> Solution``
  (subgame-perfect or Nash equilibrium, dominance, Pareto, Stackelberg).
* A :class:`Solution` is what a strategy returns: the optimal action profile (A)_opt^k, its
  utilities and every equally good alternative.

``hrcopt.decision_function(method, strategy)`` picks M and S by name from the registries of
:mod:`hrcopt.methods` and :mod:`hrcopt.strategies`.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hrcopt.core.agents import Agent
from hrcopt.core.memo import snapshot, tuple_hash
from hrcopt.core.profiles import ActionProfile
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError

History = tuple[str, ...]


@runtime_checkable
class Game(Protocol):
    """What a method builds and a strategy solves: it names its agents, in order."""

    agents: tuple[str, ...]


@dataclass(frozen=True)
class Solution:
    """The result of a strategy: ``profile`` is the optimal action profile (A)_opt^k of Eq. 6
    (None when the outcome is a lottery over a chance node); ``utilities`` its utilities
    (expected over chance nodes); ``alternatives`` every optimal profile the strategy found
    (ties, several equilibria), ``profile`` being the first of them; ``plan`` the action
    chosen at every decision node (tree strategies only)."""

    strategy: str
    profile: ActionProfile | None
    utilities: tuple[float, ...]
    alternatives: tuple[ActionProfile, ...] = ()
    plan: Mapping[History, str] = field(default_factory=dict)

    @classmethod
    def of(cls, strategy: str, profile: ActionProfile | None, utilities: tuple[float, ...], alternatives: tuple[ActionProfile, ...],
           plan: Mapping[History, str]) -> Solution:
        """The same object as ``Solution(...)`` of every field, without the frozen dataclass's
        ``__init__`` (a new decision makes one per call)."""
        solution = object.__new__(cls)
        solution.__dict__.update(strategy=strategy, profile=profile, utilities=utilities, alternatives=alternatives, plan=plan)
        return solution


class Method(Protocol):
    """M of Eq. 6: models an iteration under a metric set as a game. ``plans_ahead`` is True for
    a method whose game depends on the task state the iteration is played in, not only on
    the iteration (the Bellman method of Eq. 8 looks at what the state leads to). A method
    that does not plan ahead builds its game from the iteration's shape (agents, constraint,
    order), its time, the humans' probabilities and the utilities f_u gives (Eq. 7): the
    quantities a metric set reads (Eq. 15) enter through f_u only, so the decisions made on
    it are kept per utility table (:meth:`hrcopt.tasks.decisions.FrameworkRobot.decision_after`)."""

    name: str
    plans_ahead: bool

    def build(self, iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> Game: ...


class Strategy(Protocol):
    """S of Eq. 6: chooses the optimal action profile of a game, given the actions already
    observed (the human's move the robot reacts to)."""

    name: str

    def solve(self, game: Any, given: Mapping[str, str] | None = None) -> Solution: ...


#: The tie-breaking rules by name (a list of action names is a rule too: see :class:`TieBreak`).
TIE_RULES = ("first", "prefer-wait", "random")


@dataclass(frozen=True)
class TieBreak:
    """How d_{M,S} chooses among equally good actions (a tie of the strategy, Eq. 9's argmax
    holding several actions): every strategy takes the first optimal action in the order of
    the feasible actions, and this rule is that order.

    * ``"first"`` (the default): the order the task lists its actions in;
    * ``"prefer-wait"``: the action that lasts least first (a wait of 0 s before a hand-over
      of 6 s), then the order listed;
    * ``"random"``: an order drawn from ``seed`` and the situation (the agent, the actions it
      observed and its feasible actions): the same situation always draws the same order, so
      a policy, its exact value and a replay are reproducible;
    * a tuple of action names, ``("wait", "help")``: those first, in that order, then the
      others as listed."""

    rule: str | tuple[str, ...] = "first"
    seed: int = 0

    def __post_init__(self) -> None:
        rule = self.rule
        if isinstance(rule, (list, tuple)):
            names = tuple(rule)
            if not names or not all(isinstance(a, str) and a for a in names) or len(set(names)) != len(names):
                raise InvalidGameError(f"tie_break: expected {', '.join(TIE_RULES)} or a list of distinct action names, "
                                       f"got {list(rule)!r}")
            object.__setattr__(self, "rule", names)
        elif rule not in TIE_RULES:
            raise InvalidGameError(f"tie_break: expected {', '.join(TIE_RULES)} or a list of action names, got {rule!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidGameError(f"tie_break seed: expected an integer >= 0, got {self.seed!r}")

    @property
    def label(self) -> str:
        """The rule as a file writes it: ``first``, ``prefer-wait``, ``random`` or ``[wait, help]``."""
        return self.rule if isinstance(self.rule, str) else "[" + ", ".join(self.rule) + "]"

    def order(self, agent: Agent, feasible: tuple[str, ...], given: tuple[tuple[str, str], ...] = ()) -> tuple[str, ...]:
        """``feasible`` (actions of ``agent``, in the order listed) in the order ties go by."""
        rule = self.rule
        if rule == "first":
            return feasible
        if rule == "prefer-wait":
            return tuple(sorted(feasible, key=lambda a: agent.action(a).duration))  # stable: then as listed
        if rule == "random":  # drawn over the names sorted: the order they are listed in plays no part
            names = tuple(sorted(feasible))
            situation = repr((agent.name, tuple(sorted(given)), names)).encode()
            rng = np.random.default_rng([self.seed, zlib.crc32(situation)])
            return tuple(names[i] for i in rng.permutation(len(names)))
        rank = {a: k for k, a in enumerate(rule)}
        return tuple(sorted(feasible, key=lambda a: rank.get(a, len(rank))))


FIRST = TieBreak()


@dataclass(frozen=True)
class DecisionFunction:
    """d_{M,S}: ``decide(iteration, metrics, given, feasible)`` models the iteration with the
    method (whose utilities come from f_u, Eq. 7, for the metric set) over the agents'
    ``feasible`` actions {A}^k (Eq. 3: a task's legal actions in the state) and returns the
    strategy's Solution, whose ``profile`` is (A)_opt^k. ``given`` holds actions already
    observed; ``tie_break`` (:class:`TieBreak`) decides among equally good actions.

    The caches key by the method and the strategy themselves: give values (a frozen dataclass
    equal by its parameters; the library's methods and strategies without parameters are one
    object each). Any other object is deep-copied here, so changing it afterwards changes
    nothing this decision function computes."""

    method: Method
    strategy: Strategy
    utility: UtilityFunction = field(default_factory=UtilityFunction)
    tie_break: TieBreak = FIRST

    def __post_init__(self) -> None:
        # a method or strategy that is not a value is the decision function's own copy (the
        # caches key by them: see hrcopt.core.memo); the library's are values
        object.__setattr__(self, "method", snapshot(self.method))
        object.__setattr__(self, "strategy", snapshot(self.strategy))
        if not isinstance(self.tie_break, TieBreak):
            object.__setattr__(self, "tie_break", TieBreak(self.tie_break))
        object.__setattr__(self, "_hash", tuple_hash((self.method, self.strategy, self.utility, self.tie_break)))
        object.__setattr__(self, "plans_ahead", bool(getattr(self.method, "plans_ahead", False)))
        solver = getattr(self.strategy, "iteration_solver", None)  # the strategy's direct form for this method
        object.__setattr__(self, "_direct", solver(self.method) if solver is not None else None)
        object.__setattr__(self, "_reorders", self.tie_break != FIRST)  # whether ties go by another order than the actions'

    def __hash__(self) -> int:  # computed once: a key of the caches that hold decisions
        return self._hash  # type: ignore[attr-defined]

    def game(self, iteration: Iteration, metrics: MetricSet) -> Game:
        """The method's model of the iteration under ``metrics``."""
        return self.method.build(iteration, _metric_set(metrics), self.utility)

    def decide(self, iteration: Iteration, metrics: MetricSet, given: Mapping[str, str] | None = None,
               feasible: Mapping[str, tuple[str, ...]] | None = None) -> Solution:
        """(A)_opt^k = d_{M,S}((U)_A^k) (Eq. 6) under ``metrics`` (a MetricSet; a
        registered one by name: ``hrcopt.tasks.decisions.decide``) over the ``feasible`` actions of the agents it
        names (agent -> its actions legal now; an agent left out: all of its actions), each
        agent's feasible actions in the order of :attr:`tie_break` (the strategies break ties
        by that order). The method and the strategy cache what they compute per input (the
        tree per iteration and metric set, its solution per subgame): the same inputs again
        cost a look-up. A strategy may solve the method's game from the iteration directly
        (``strategy.iteration_solver(method)``: a callable ``(iteration, metrics, utility,
        given) -> Solution``, or None where it builds the game after all), the same solution
        without the game's objects (the subgame-perfect one of a small PIEF tree:
        :func:`hrcopt.strategies.nash.small_tree_solution`); the iteration object then keeps
        the decision (:meth:`Iteration.memo`)."""
        if feasible or self._reorders:  # type: ignore[attr-defined]
            iteration = self.feasible_iteration(iteration, given, feasible)
        if type(metrics) is not MetricSet:
            metrics = _metric_set(metrics)
        direct = self._direct  # type: ignore[attr-defined]
        if direct is None:
            return self.strategy.solve(self.method.build(iteration, metrics, self.utility), given)
        return iteration.memo(("decision", self, metrics, tuple(given.items()) if given else ()), self._solve_directly, iteration, metrics, given)

    def _solve_directly(self, iteration: Iteration, metrics: MetricSet, given: Mapping[str, str] | None) -> Solution:
        """The strategy's direct solution of the iteration (:meth:`decide`), or, where it has
        none, the solution of the method's game."""
        return self._direct(iteration, metrics, self.utility, given) or self.strategy.solve(  # type: ignore[attr-defined]
            self.method.build(iteration, metrics, self.utility), given)

    def feasible_iteration(self, iteration: Iteration, given: Mapping[str, str] | None = None,
                           feasible: Mapping[str, tuple[str, ...]] | None = None) -> Iteration:
        """The iteration the method models: every agent that has not acted (not in ``given``)
        keeps its ``feasible`` actions (all of them when not named), in the tie-break order."""
        seen = tuple(given.items()) if given else ()
        actions = {}
        for agent in iteration.agents:
            if given and agent.name in given:
                continue
            names = agent.action_names
            if feasible and agent.name in feasible:
                allowed = set(feasible[agent.name])
                names = tuple(a for a in names if a in allowed)
            actions[agent.name] = self.tie_break.order(agent, names, seen)
        return iteration.with_actions(actions)


def _metric_set(metrics: MetricSet) -> MetricSet:
    """``metrics``, a MetricSet. The core knows no registry (the layers point one way): a name is
    resolved above it, by ``hrcopt.tasks.decisions.decide(task, "C2", ...)`` or
    ``hrcopt.metrics.get_metric_set("C2")``."""
    if not isinstance(metrics, MetricSet):
        raise InvalidGameError(f"metrics must be a MetricSet, got {metrics!r}; for a registered metric set by its name "
                               f"use hrcopt.metrics.get_metric_set({metrics!r}) or hrcopt.tasks.decisions.decide(task, {metrics!r}, ...)")
    return metrics

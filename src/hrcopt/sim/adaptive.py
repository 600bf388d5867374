"""The adaptive robot: it does not know the human in advance and learns it while playing, in any
finite task whose human draws i.i.d. actions.

Before the first action the robot holds a Dirichlet prior over the human's action
probabilities (:class:`hrcopt.humans.bayesian.DirichletHuman`). Each time it sees the human's
action it updates the posterior and reacts as the robot it would be if the posterior mean were
the human (certainty equivalence):

* ``planner`` a metric set (``"C3"``, say): the framework's robot under that metric set
  (d_{M,S}; C3 re-makes its choice between the C1 and C2 reactions, Eq. 14, 15, from the
  estimate), re-planned for the estimate;
* ``planner="optimal"``: the optimal policy of :mod:`hrcopt.sim.optimal` for the estimate.

Estimates are rounded to ``resolution`` (0.01 by default) so that plans are cached per
estimate: a game of 40 cubes solves at most a few hundred small problems.

The known-model counterpart (the same planner told the true human) plays the same human streams
(the paired games of :mod:`hrcopt.sim.engine`), so the *regret* ``adaptive time - known-model
time`` is estimated with low variance, game by game; its expectation is also given exactly
(:mod:`hrcopt.sim.exact`).

Two implementations: :func:`play_adaptive_game`, the readable per-game loop through the core
turn loop, and :func:`simulate_adaptive`, vectorized over games on the task in array form, which
the tests compare game by game.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrcopt.core.task import by_agent, play_task
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError
from hrcopt.humans import inverse_draw
from hrcopt.humans.bayesian import DirichletHuman, model_of_key, probabilities_of_keys, rounded_key
from hrcopt.methods.tabular import TaskTable, tabulate
from hrcopt.metrics import get_metric_set
from hrcopt.sim.engine import MAX_ITERATIONS, PlayedGames, UniformStream, as_generator, check_games, play_games
from hrcopt.sim.exact import evaluate
from hrcopt.sim.result import Estimate, estimate
from hrcopt.methods.bellman import solve_tasks
from hrcopt.sim.optimal import objective_weights, optimal_robot
from hrcopt.tasks.decisions import FrameworkRobot

@dataclass(frozen=True, eq=False)
class AdaptiveRobot:
    """A robot that estimates the human (agent ``human``, default the task's only one) with a
    Dirichlet posterior and plans with ``planner`` (a metric set, by name or object, or
    "optimal") on the estimate rounded to ``resolution``; ``objective`` is the optimal
    planner's (time to completion by default)."""

    task: Any
    planner: str | MetricSet = "optimal"
    prior: DirichletHuman | None = None
    resolution: float = 0.01
    objective: Any = None
    human: str | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        humans = [a.name for a in self.task.agents if a.kind == "human"]
        if self.human is None:
            if len(humans) != 1:
                raise InvalidGameError(f"the task has {len(humans)} humans ({', '.join(humans)}); say which one the robot learns")
            object.__setattr__(self, "human", humans[0])
        elif self.human not in humans:
            raise InvalidGameError(f"{self.human!r} is not a human agent of the task; its humans are {', '.join(humans)}")
        others = [h for h in humans if h != self.human]
        if others:
            raise InvalidGameError(f"the adaptive robot learns one human; the task also has {', '.join(others)}")
        actions = self.agent.action_names
        prior = DirichletHuman((1.0,) * len(actions), None, actions) if self.prior is None else self.prior
        if not isinstance(prior, DirichletHuman):
            raise InvalidGameError(f"prior must be a DirichletHuman, got {type(prior).__name__}")
        if prior.actions != actions:
            raise InvalidGameError(f"the prior is over the actions {', '.join(prior.actions)}; the human's are {', '.join(actions)}")
        if any(prior.counts):
            raise InvalidGameError(f"the prior must have no counts yet, got {prior.counts}; put them in alpha")
        object.__setattr__(self, "prior", prior)
        if not (isinstance(self.planner, str) and self.planner == "optimal"):
            object.__setattr__(self, "planner", get_metric_set(self.planner, self.task))
        rounded_key(np.full((1, len(actions)), 1.0 / len(actions)), self.resolution)  # checks the resolution

    @property
    def agent(self):  # noqa: ANN201 - the learned human's Agent
        return next(a for a in self.task.agents if a.name == self.human)

    @property
    def planner_name(self) -> str:
        return self.planner if isinstance(self.planner, str) else self.planner.name

    @property
    def name(self) -> str:
        return f"adaptive {self.planner_name}"

    @property
    def table(self) -> TaskTable:
        if "table" not in self._cache:
            self._cache["table"] = tabulate(self.task)
        return self._cache["table"]

    def plan(self, model: Any) -> np.ndarray:
        """The planner's policy (slots on :attr:`table`) for a human believed to be ``model``."""
        if isinstance(self.planner, str):
            return optimal_robot(self.task, self.objective, {self.human: model}, self.table).policy
        return self.table.policy_from(FrameworkRobot(self.planner, humans={self.human: model}))

    def policy_for_key(self, key: Sequence[int]) -> np.ndarray:
        """The cached plan for a rounded estimate (integer key of :func:`rounded_key`)."""
        return self.policies_for_keys([key])[0]

    def policies_for_keys(self, keys: Sequence[Sequence[int]]) -> list[np.ndarray]:
        """The cached plans of many rounded estimates; those not cached yet solved together
        (the optimal planner: :func:`~hrcopt.methods.bellman.solve_tasks`, each as if alone)."""
        keys = [tuple(int(k) for k in key) for key in keys]
        missing = list(dict.fromkeys(k for k in keys if k not in self._cache))
        if missing:
            if isinstance(self.planner, str):
                theta = probabilities_of_keys(np.array(missing), self.resolution)
                plans = [plan.policy for plan in solve_tasks(self.table, self.table.iid_probabilities(theta, self.prior.actions),  # type: ignore[union-attr]
                                                             self.table.cost(objective_weights(self.objective, self.task)))]
            else:
                plans = [self.plan(model_of_key(k, self.resolution, self.prior.actions)) for k in missing]  # type: ignore[union-attr]
            self._cache.update(zip(missing, plans))
        return [self._cache[k] for k in keys]

    def known_policy(self, model: Any) -> np.ndarray:
        """The same planner told the true human: the known-model robot the regret compares to."""
        return self.plan(model)

    def react(self, belief: DirichletHuman, turn: Any) -> str:
        """The robot's action in ``turn``, ``belief`` already including the human's action of
        the iteration."""
        key = rounded_key(belief.mean[None, :], self.resolution)[0]
        n = self.table.node(turn.start, turn.actions)
        return self.table.legal[n][int(self.policy_for_key(key)[n])]


@dataclass(frozen=True)
class AdaptiveGame:
    """One game of the adaptive robot: total time, the human's actions, the final belief."""

    time: float
    human_actions: tuple[str, ...]
    errors: int
    belief: DirichletHuman


def play_adaptive_game(robot: AdaptiveRobot, human_actions: Iterable[str]) -> AdaptiveGame:
    """The readable reference: one game through the core turn loop, the human's actions read in
    order from ``human_actions`` (which must be long enough), the robot updating its belief
    after each."""
    stream = iter(list(human_actions))
    state = {"belief": robot.prior}

    def human(turn) -> str:  # noqa: ANN001
        try:
            action = next(stream)
        except StopIteration:
            raise InvalidGameError("the human sequence ended before the task was complete") from None
        state["belief"] = state["belief"].update(action)
        return action

    def decide(turn) -> str:  # noqa: ANN001
        return robot.react(state["belief"], turn)

    choosers = {a.name: (human if a.name == robot.human else decide) for a in robot.task.agents}
    played = play_task(robot.task, by_agent(choosers))
    moves = [m for m in played.record.moves if m.agent == robot.human]
    return AdaptiveGame(played.time, tuple(m.action for m in moves), sum(1 for m in moves if m.progress < 0), state["belief"])


def _adaptive_games(robot: AdaptiveRobot, p: np.ndarray, stream: UniformStream,
                    max_iterations: int = MAX_ITERATIONS) -> PlayedGames:
    """Vectorized games of the adaptive robot against ``stream``: the generic engine, told each
    human draw (the counts of the posterior, before the robot decides) and asking the robot's
    plan for each game's rounded estimate."""
    table = robot.table
    index = {a: k for k, a in enumerate(robot.prior.actions)}  # type: ignore[union-attr]
    slot_action = np.full(table.children.shape, -1, dtype=np.int64)
    for n in table.chances:
        for k, a in enumerate(table.legal[n]):
            slot_action[n, k] = index[a]
    alpha = np.array(robot.prior.alpha)  # type: ignore[union-attr]
    counts = np.zeros((stream.games, alpha.size))

    def observe(games: np.ndarray, nodes: np.ndarray, slots: np.ndarray) -> None:
        counts[games, slot_action[nodes, slots]] += 1

    def decide(games: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        post = counts[games] + alpha
        keys = rounded_key(post / post.sum(axis=1, keepdims=True), robot.resolution)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        plans = np.stack([robot.policy_for_key(k) for k in uniq])
        return plans[inverse.ravel(), nodes]

    return play_games(table, p, decide, stream, max_iterations=max_iterations, observe=observe)


@dataclass(frozen=True)
class AdaptiveResult:
    """An adaptive robot against its known-model counterpart on the same human streams.

    ``regret`` is the paired mean of (adaptive - known) times, ``regret_se`` its standard
    error; ``known_exact`` the known-model robot's exact expected time. ``labels`` describe the
    point (cubes, ratio, pass time for the assembly task). Every Monte Carlo figure of
    :meth:`row` has its standard error and 95 % interval (:mod:`hrcopt.sim.result`)."""

    model: Any
    planner: str
    games: int
    adaptive: PlayedGames
    known: PlayedGames
    known_exact: float
    labels: Mapping[str, Any] = field(default_factory=dict)

    @property
    def regret_estimate(self) -> Estimate:
        """The paired games' mean of (adaptive - known) times and its standard error."""
        return estimate(self.adaptive.time - self.known.time)

    @property
    def regret(self) -> float:
        return self.regret_estimate.mean

    @property
    def regret_se(self) -> float:
        return self.regret_estimate.standard_error

    @property
    def relative_regret(self) -> float:
        """Regret as a fraction of the known-model robot's exact expected time."""
        return self.regret / self.known_exact

    def figures(self) -> dict[str, Estimate]:
        """The Monte Carlo figures of the point by column name: the adaptive and the known-model
        robots' mean times and human errors per game, the regret and the relative regret (in %
        of the exact known-model time, a constant: its standard error scales with it)."""
        regret = self.regret_estimate
        return {"adaptive_mean": estimate(self.adaptive.time), "known_mean": estimate(self.known.time),
                "regret": regret, "relative_regret_pct": regret.scaled(100.0 / self.known_exact),
                "adaptive_errors": estimate(self.adaptive.errors), "known_errors": estimate(self.known.errors)}

    def row(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.labels)
        labels = getattr(self.model, "labels", None)
        out.update(labels() if callable(labels) else {f"P({a})": p for a, p in self.model.probabilities.items()})
        out.update({"planner": self.planner, "games": self.games})
        for name, e in self.figures().items():
            out.update(e.columns(name))
            if name == "adaptive_mean":  # the population std (ddof = 0) of the adaptive robot's times
                out["adaptive_std"] = float(self.adaptive.time.std())
            elif name == "known_mean":
                out["known_exact"] = self.known_exact
        return out


def simulate_adaptive(robot: AdaptiveRobot, model: Any, games: int = 1000, seed=1, labels: Mapping[str, Any] | None = None,
                      max_iterations: int = MAX_ITERATIONS) -> AdaptiveResult:
    """``games`` paired games of the adaptive robot and of its known-model counterpart against
    the human ``model`` (vectorized over games; every draw from the Generator of ``seed``)."""
    if not isinstance(robot, AdaptiveRobot):
        raise InvalidGameError(f"robot must be an AdaptiveRobot, got {type(robot).__name__}")
    if not hasattr(model, "action_probabilities"):
        raise InvalidGameError(f"model must be a human behaviour model (an ActionDistribution, say), got {type(model).__name__}")
    games = check_games(games)
    table = robot.table
    agent = robot.agent
    p = table.chance_probabilities(lambda s, a: model.action_probabilities(s, a) if a.name == agent.name else {})
    stream = UniformStream(games, as_generator(seed))
    known = robot.known_policy(model)
    adaptive = _adaptive_games(robot, p, stream, max_iterations)
    fixed = play_games(table, p, known, stream, max_iterations=max_iterations)
    exact = evaluate(table, p, known).mean
    return AdaptiveResult(model, robot.planner_name, games, adaptive, fixed, exact, dict(labels or {}))


def reference_stream(model: Any, agent: Any, games: int, seed, length: int) -> list[list[str]]:
    """The human actions the vectorized engine draws for ``games`` games (``length`` each) with
    this seed: the inversion of the same uniform numbers (for the tests' game-by-game check)."""
    stream = UniformStream(games, as_generator(seed))
    probabilities = model.action_probabilities(None, agent)
    return [[inverse_draw(probabilities, u) for u in stream.take(np.full(length, k), np.arange(length))]
            for k in range(games)]


__all__ = [
    "AdaptiveGame", "AdaptiveResult", "AdaptiveRobot", "play_adaptive_game", "reference_stream",
    "simulate_adaptive",
]

"""The best possible robot for a task: the task as a Markov decision process solved exactly by
the Bellman method (Eq. 8), for any finite task.

C3 (Eq. 14, 15) picks one of two fixed reaction tables, C1 or C2, once per game. The framework
also allows a Bellman method, so here the robot may react differently in every state:

* **State**: the task's state at the start of an iteration, plus the actions played so far in
  the iteration at each robot decision (the task in array form,
  :class:`~hrcopt.methods.tabular.TaskTable`: the humans are chance nodes with their behaviour's
  probabilities, the robot's nodes are decisions).
* **Cost** of an iteration: the weighted sum of additive metrics of the catalogue
  (:mod:`hrcopt.metrics`), ``sum_m eps_m M_m`` measured on the moves played (Eq. 7's weights):
  a metric set's :attr:`~hrcopt.core.utility.MetricSet.weights`, time to completion by
  default.
* The problem is a stochastic shortest path problem (gamma = 1); the solver
  (:func:`hrcopt.methods.bellman.solve_task`) only ever returns policies that complete the task
  and certifies the answer by the Bellman residual (Bertsekas and Yu 2016, SSP under weak
  conditions).

A task's legal actions carry its rules (for the assembly task, the correction rule: "immediate"
or "deferred", a parameter of its task; its optimal robot as a reaction table is
:func:`hrcopt.tasks.assembly.optimal_assembly_policy`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.task import Turn
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError
from hrcopt.methods.bellman import TaskPlan, solve_task
from hrcopt.methods.tabular import TaskTable, tabulate
from hrcopt.metrics import get_metric_set, stage_weights

__all__ = ["HORIZONS", "TIME", "OptimalRobot", "WholeTaskTree", "objective_weights", "optimal_robot",
           "whole_task_tree"]

#: The default objective: the time to completion alone (Eq. 16's quantity).
TIME: Mapping[str, float] = {"time_to_completion": 1.0}


def objective_weights(objective: MetricSet | str | Mapping[str, float] | None, task: Any = None) -> dict[str, float]:
    """What the robot minimises, ``metric -> eps``: a metric set's weights (by name or object),
    a mapping of weights, or (None) the time to completion."""
    if objective is None:
        return dict(TIME)
    if isinstance(objective, (MetricSet, str)):
        metrics = get_metric_set(objective, task)
        return stage_weights(metrics.weights, f"metric set {metrics.name!r}", task)
    return stage_weights(dict(objective), "the objective", task)


def _humans(task: Any, humans: Mapping[str, Any] | None) -> dict[str, Any]:
    found = dict(getattr(task, "behaviour", {}) or {}) if humans is None else dict(humans)
    missing = [a.name for a in task.agents if a.kind == "human" and a.name not in found]
    if missing:
        raise InvalidGameError(f"the optimal robot plans on the humans' behaviour: give a model for {missing[0]!r}")
    return found


@dataclass(frozen=True, eq=False)
class OptimalRobot:
    """The optimal robot of a task for an objective and the humans' models: called with a turn
    (a chooser), it plays the Bellman method's policy. ``plan`` holds the exact expected cost
    from every state and the Bellman residual that certifies it."""

    table: TaskTable
    plan: TaskPlan
    weights: Mapping[str, float]
    humans: Mapping[str, Any]
    name: str = "optimal"

    @property
    def policy(self) -> np.ndarray:
        """The slot chosen at every decision node of :attr:`table`."""
        return self.plan.policy

    @property
    def expected_cost(self) -> float:
        """The expected cost of a whole task (from the initial state)."""
        return self.plan.expected_cost

    @property
    def residual(self) -> float:
        return self.plan.residual

    def __call__(self, turn: Turn) -> str:
        n = self.table.node(turn.start, turn.actions)
        return self.table.legal[n][int(self.plan.policy[n])]

    def decision_points(self) -> list[dict[str, Any]]:
        """Every decision of the robot: the state at the iteration's start, the actions
        observed in the iteration, the robot's action."""
        rows = []
        for n in self.table.decisions:
            turn = self.table.turns[n]
            rows.append({"state": turn.start, "observed": dict(zip(turn.iteration.agent_names, turn.actions)),
                         "action": self.table.legal[n][int(self.plan.policy[n])]})
        return rows


def optimal_robot(task: Any, objective: MetricSet | str | Mapping[str, float] | None = None,
                  humans: Mapping[str, Any] | None = None, table: TaskTable | None = None, tol: float = 1e-9,
                  tie_break: float = 1e-9) -> OptimalRobot:
    """The optimal robot of ``task``: minimum expected ``objective`` (default: time to
    completion) over every policy that completes the task, against ``humans`` (agent name ->
    behaviour model; default: the task's own)."""
    weights = objective_weights(objective, task)
    models = _humans(task, humans)
    table = tabulate(task) if table is None else table

    def behaviour(state, agent):  # noqa: ANN001, ANN202
        return models[agent.name].action_probabilities(state, agent)

    plan = solve_task(table, table.chance_probabilities(behaviour), table.cost(weights), tol, tie_break)
    return OptimalRobot(table, plan, weights, models)


@dataclass(frozen=True, eq=False)
class WholeTaskTree:
    """A task unrolled over ``tree.iterations`` iterations (:mod:`hrcopt.methods.task_tree`)
    with the humans' probabilities, solved by backward induction for ``weights``; the leaves at
    the horizon are worth ``terminal`` (the optimal robot's expected cost to complete, or 0)."""

    tree: Any
    values: Any
    weights: Mapping[str, float]
    horizon: str
    plan: TaskPlan | None = None
    p: Any = None

    @property
    def value(self) -> float:
        """The expected cost from the root (with ``horizon="optimal"``: the optimal expected
        cost of the whole task, whatever the number of iterations)."""
        return self.values.value

    def first_choices(self) -> dict[tuple[str, ...], str]:
        """The robot's choice at each of its nodes in the first iteration, by the actions
        observed before it."""
        from hrcopt.methods.tabular import DECISION

        tree, table = self.tree, self.tree.table
        out = {}
        for k in range(min(len(tree.levels), len(table.task.agents))):  # the first iteration's depths
            level, choice = tree.level(k), self.values.by_level[1][k]
            for x in np.flatnonzero(level["kind"] == DECISION):
                n = int(level["node"][x])
                out[table.turns[n].actions] = table.legal[n][int(choice[x])]
        return out


    def first_ties(self, tol: float = 1e-9) -> dict[tuple[str, ...], dict[str, float]]:
        """The robot's ties in the first iteration (with ``horizon="optimal"``; none otherwise),
        by the actions observed before it: each tied action's expected cost to complete the
        task, the Bellman method's Q (Eq. 8), which the tree's backward induction gives there
        when its horizon is worth the optimal cost; the tree takes the first tied slot."""
        if self.plan is None:
            return {}
        from hrcopt.methods.bellman import action_costs

        table = self.tree.table
        return {table.turns[n].actions: {a: costs[a] for a in tied}
                for n, (costs, tied) in action_costs(table, self.p, table.cost(self.weights), self.plan.values, tol).items()
                if table.node_state[n] == 0 and len(tied) > 1}


HORIZONS = ("optimal", "zero")


def whole_task_tree(task: Any, iterations: int, objective: MetricSet | str | Mapping[str, float] | None = None,
                    humans: Mapping[str, Any] | None = None, horizon: str = "optimal") -> WholeTaskTree:
    """The game tree of ``task`` over ``iterations`` iterations: the humans chance nodes with
    their models' probabilities, the robot choosing to minimise ``objective`` (default: time to
    completion); a leaf at the horizon is worth the optimal expected cost to complete the task
    from its state (``horizon="optimal"``: the Bellman method's V, so that the root's value is
    the optimal expected cost) or nothing (``"zero"``: the cost of the iterations alone)."""
    from hrcopt.methods.task_tree import unroll

    if horizon not in HORIZONS:
        raise InvalidGameError(f"unknown horizon {horizon!r}; expected one of {', '.join(HORIZONS)}")
    weights = objective_weights(objective, task)
    models = _humans(task, humans)
    table = tabulate(task)
    p = table.chance_probabilities(lambda state, agent: models[agent.name].action_probabilities(state, agent))
    cost = table.cost(weights)
    plan = solve_task(table, p, cost) if horizon == "optimal" else None
    tree = unroll(table, iterations)
    return WholeTaskTree(tree, tree.solve(p, cost, plan.values if plan is not None else None), weights, horizon, plan, p)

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

For the assembly task the legal actions carry the correction rule: "immediate" (the paper's
robot corrects a human error at once: C1, C2 and C3 all answer b with c) or "deferred" (any
time before completion), a parameter of :class:`~hrcopt.tasks.assembly.AssemblyTask`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.task import Turn
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError
from hrcopt.humans import HumanModel
from hrcopt.methods.bellman import TaskPlan, solve_task
from hrcopt.methods.tabular import TaskTable, tabulate
from hrcopt.metrics import get_metric_set, stage_weights
from hrcopt.tasks.assembly import AssemblyTask, Durations
from hrcopt.tasks.assembly.simulation import ReactionPolicy

__all__ = ["TIME", "OptimalRobot", "objective_weights", "optimal_assembly_policy", "optimal_robot"]

#: The default objective: the time to completion alone (Eq. 16's quantity).
TIME: Mapping[str, float] = {"time_to_completion": 1.0}


def objective_weights(objective: MetricSet | str | Mapping[str, float] | None, task: Any = None) -> dict[str, float]:
    """What the robot minimises, ``metric -> eps``: a metric set's weights (by name or object),
    a mapping of weights, or (None) the time to completion."""
    if objective is None:
        return dict(TIME)
    if isinstance(objective, (MetricSet, str)):
        metrics = get_metric_set(objective, task)
        return stage_weights(metrics.weights, f"metric set {metrics.name!r}")
    return stage_weights(dict(objective), "the objective")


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


def optimal_assembly_policy(cubes: int, durations: Durations, model: HumanModel,
                            objective: MetricSet | str | Mapping[str, float] | None = None,
                            correction: str = "immediate") -> tuple[ReactionPolicy, OptimalRobot]:
    """The optimal robot of the assembly task as a reaction table ``[placed, wrong, h]`` (for
    the paper's study and its fast paths), with the robot itself."""
    from hrcopt.sim.points import assembly_table

    task = AssemblyTask(durations, cubes, correction)
    best = optimal_robot(task, objective, {"human": model}, assembly_table(cubes, durations, correction))
    return ReactionPolicy.from_slots(best.table, best.policy, "optimal"), best

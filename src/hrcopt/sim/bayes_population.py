"""The Bayes-adaptive robot's population experiment: the robot of
:mod:`hrcopt.sim.bayes_adaptive` and the posterior-mean robot on the population they are built
for (their true values, with rigorous brackets), and every robot against humans drawn from
that population, each evaluated exactly: the two learners, the optimum planned on the
population's mean and the optimum knowing the human (the bound nobody reaches), and any metric
sets the caller names (the robots a task ships, each planned on the population's mean and on
the human's own probabilities).

A gain of the Bayes-adaptive robot is *established* only when its bracket lies below the
posterior-mean robot's: the true values come from a quadrature, the brackets are rigorous.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError
from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot, PolicyValue

__all__ = ["PopulationComparison", "compare_on_population", "gain_established", "gain_message"]


@dataclass(frozen=True)
class PopulationComparison:
    """The robots on one population (Dirichlet ``alpha``): the Bayes-adaptive and the
    posterior-mean robots' true values with their brackets (``population``); over humans drawn
    from the population (``theta`` [M, K]), each robot's exact expected cost per human
    (``per_human``): the two learners, each metric set given (knowing the human, and on the
    population's mean), the optimum on the population's mean, and the optimum knowing the human."""

    alpha: tuple[float, ...]
    horizon: int
    population: tuple[PolicyValue, PolicyValue]
    theta: np.ndarray
    per_human: Mapping[str, np.ndarray]
    labels: Mapping[str, Any] = field(default_factory=dict)

    @property
    def gain(self) -> float:
        """How much less the Bayes-adaptive robot costs than the posterior-mean one (true values)."""
        return self.population[1].value - self.population[0].value

    @property
    def gain_established(self) -> bool:
        """Whether the Bayes-adaptive robot's bracket lies below the posterior-mean robot's."""
        return gain_established(*self.population)

    def gain_message(self) -> str:
        """One line: the gain, or why none is claimed."""
        return gain_message(*self.population)

    @property
    def gain_pct(self) -> float:
        return 100.0 * self.gain / self.population[1].value if self.population[1].value > 0 else 0.0

    def summary(self, level: float = 0.9) -> list[dict[str, Any]]:
        """Per robot over the drawn humans: mean expected cost (with a 95 % interval of the mean),
        the central ``level`` interval over humans, and the regret against the optimum knowing
        the human (mean, its 95 % interval, and the interval over humans)."""
        oracle = self.per_human["optimal (knows the human)"]
        rows = []
        q = [(1 - level) / 2, (1 + level) / 2]
        for name, values in self.per_human.items():
            regret = values - oracle
            regret = np.where(np.abs(regret) <= 1e-9 * np.maximum(1.0, oracle), 0.0, regret)  # rounding of two exact values
            m = values.size
            se = values.std(ddof=1) / math.sqrt(m) if m > 1 else float("nan")
            rse = regret.std(ddof=1) / math.sqrt(m) if m > 1 else float("nan")
            rows.append({**dict(self.labels), "robot": name, "humans": int(m), "mean": float(values.mean()),
                         "mean_low": float(values.mean() - 1.96 * se), "mean_high": float(values.mean() + 1.96 * se),
                         "spread_low": float(np.quantile(values, q[0])), "spread_high": float(np.quantile(values, q[1])),
                         "regret": float(regret.mean()), "regret_low": float(regret.mean() - 1.96 * rse),
                         "regret_high": float(regret.mean() + 1.96 * rse),
                         "regret_spread_low": float(np.quantile(regret, q[0])), "regret_spread_high": float(np.quantile(regret, q[1]))})
        return rows


def gain_established(bayes: PolicyValue, pm: PolicyValue) -> bool:
    """Whether ``bayes``'s bracket lies below ``pm``'s: a gain no error of the quadrature can undo."""
    return bayes.high < pm.low


def gain_message(bayes: PolicyValue, pm: PolicyValue) -> str:
    """The gain of ``bayes`` over ``pm`` in words: established, or a warning that it is not."""
    gain = pm.value - bayes.value
    pct = 100.0 * gain / pm.value if pm.value > 0 else 0.0
    if gain_established(bayes, pm):
        return f"gain of the Bayes-adaptive robot {gain:.4f} s ({pct:.3f} %)"
    return (f"warning: no gain established: the Bayes-adaptive robot's bracket [{bayes.low:.2f}, {bayes.high:.2f}] s is not below "
            f"the posterior-mean robot's [{pm.low:.2f}, {pm.high:.2f}] s (true values {bayes.value:.2f} and {pm.value:.2f} s)")


def compare_on_population(robot: BayesAdaptiveRobot, humans: int, rng: np.random.Generator,
                          labels: Mapping[str, Any] | None = None,
                          metric_sets: Mapping[str, MetricSet] | None = None) -> PopulationComparison:
    """:class:`PopulationComparison` of ``robot`` on its own population (its prior), ``humans``
    drawn with ``rng``; ``metric_sets``: name -> metric set of the robots compared besides the
    learners and the optima, each planned knowing the human and on the population's mean."""
    from hrcopt.humans.bayesian import model_of_probabilities
    from hrcopt.methods.bellman import solve_tasks
    from hrcopt.sim.exact import evaluate_batch
    from hrcopt.sim.optimal import optimal_robot
    from hrcopt.tasks.decisions import FrameworkRobot

    if not isinstance(rng, np.random.Generator):
        raise InvalidGameError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if isinstance(humans, bool) or not isinstance(humans, (int, np.integer)) or humans < 2:
        raise InvalidGameError(f"humans must be an integer >= 2, got {humans!r}")
    alpha = np.asarray(robot.prior.alpha)  # type: ignore[union-attr]
    actions = robot.prior.actions  # type: ignore[union-attr]
    theta = rng.dirichlet(alpha, size=int(humans))
    table = robot.table
    per_human: dict[str, np.ndarray] = dict(robot.human_values(theta))
    measures = tuple(robot.weights)

    def cost_of(evaluations) -> np.ndarray:  # noqa: ANN001
        return np.array([sum(eps * e.measures[m] for m, eps in robot.weights.items()) for e in evaluations])

    def behaviour(model):  # noqa: ANN001, ANN202
        return table.chance_probabilities(lambda s, a: model.action_probabilities(s, a))

    models = [model_of_probabilities(th, actions) for th in theta]
    p = np.stack([behaviour(m) for m in models])
    mean_model = model_of_probabilities(alpha / alpha.sum(), actions)
    plans: dict[str, np.ndarray] = {}
    for name, metrics in (metric_sets or {}).items():
        plans[f"{name} (knows the human)"] = np.stack([table.policy_from(FrameworkRobot(metrics, humans={robot.human: m}))
                                                      for m in models])
        plans[f"{name} (population mean)"] = table.policy_from(FrameworkRobot(metrics, humans={robot.human: mean_model}))[None]
    plans["optimal (population mean)"] = optimal_robot(robot.task, robot.objective, {robot.human: mean_model},
                                                       table).policy[None]
    plans["optimal (knows the human)"] = np.stack([plan.policy for plan in solve_tasks(table, p, table.cost(robot.weights))])
    for name, policy in plans.items():
        per_human[name] = cost_of(evaluate_batch(table, p, policy, measures))
    return PopulationComparison(tuple(float(a) for a in alpha), robot.layers.H, robot.population_values(), theta, per_human,
                                dict(labels or {}))

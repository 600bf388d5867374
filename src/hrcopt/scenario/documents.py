"""The output documents of a scenario: what ``hrcopt run``, ``hrcopt simulate``, ``hrcopt
optimize`` and ``hrcopt compare`` print, as plain data (JSON-ready dicts) computed from a
:class:`~hrcopt.scenario.model.Scenario`: the decisions in the first state, the paired Monte
Carlo or exact evaluation against a baseline (Eq. 16, 17), the optimal robot (Eq. 8) and a
comparison of robots under an objective."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from hrcopt.core.utility import MetricSet
from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.scenario.model import ERRORS, TIME, Scenario, one_line
from hrcopt.sim.policy import PolicyTable, tie_document


def run_document(scenario: Scenario) -> dict[str, Any]:
    """What ``hrcopt run`` prints: the decisions in the first state (and the quantities
    used), as plain data, and the ``[simulation]`` run when the file has one."""
    doc: dict[str, Any] = {
        "scenario": scenario.name, "source": scenario.source, "method": scenario.method, "strategy": scenario.strategy,
        "metrics": scenario.metrics, "order": scenario.order, "agents": [a.name for a in scenario.agents],
    }
    quantities = scenario.quantities()
    if quantities:  # Eq. 15 is infinite when no task unit is ever completed: written "inf"
        doc["quantities"] = {q: (v if math.isfinite(v) else str(v)) for q, v in quantities.items()}
    rows = []
    robot, start = scenario.robot(), scenario.initial_state()
    for given, solution in scenario.decisions():
        row: dict[str, Any] = {"given": given}
        row.update(solution_document(solution))
        row["tie"] = _tie(robot, start, given)
        if not all(math.isfinite(u) for u in row["utilities"]):
            raise ScenarioError(
                f"{scenario.source}: agents: expected durations and scenario.iteration_time whose utilities "
                f"t G R / t_a (Eq. 12) are finite, got {row['utilities']} after {given}"
            )
        rows.append(row)
    doc["decisions"] = rows
    if scenario.simulation is not None:
        spec = scenario.simulation
        doc["simulation"] = simulation_document(scenario, [scenario.metrics, spec.baseline], spec.games, spec.seed)
    return doc


def decision_ties(scenario: Scenario, robot: Any) -> list[tuple[dict[str, str], dict[str, Any]]]:
    """(the observed actions, the tie) of every decision in the first state that a tie decided
    (``hrcopt run`` and ``hrcopt tree`` of one iteration)."""
    start = scenario.initial_state()
    found = ((given, _tie(robot, start, given)) for given in scenario.observed_profiles())
    return [(given, tie) for given, tie in found if tie is not None]


def _tie(robot: Any, start: Any, given: Mapping[str, str]) -> dict[str, Any] | None:
    """The tie that decided the robot's action after ``given`` (the rule, each tied branch's
    utility: :attr:`~hrcopt.tasks.decisions.Decision.tie`); None without one, or when no
    robot acts next (a lottery, several agents at once)."""
    if not given or robot.decision.plans_ahead:
        return None
    try:
        return robot.decision_after(start, given).tie
    except HrcoptError:
        return None


def simulation_document(scenario: Scenario, metric_sets: Sequence[str | MetricSet] | None = None, games: int = 10_000,
                        seed: int = 1, exact: bool = False, humans: Mapping[str, Any] | None = None,
                        start: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The paired Monte Carlo (or, ``exact``, the exact evaluation) of any number of metric
    sets' robots as plain data, the task played from its first state or from ``start`` (a state
    as JSON, ``{"done": 1}``): per robot the mean, population std, min and max of the total
    time, the expected number of human errors, Eq. 17's error ratio and the file's own metrics
    (``measures``: a game's total, or for ``over_iterations = "max"`` its largest iteration's,
    as ``over_iterations`` says per metric); every robot but the last against the last (the baseline,
    ``comparisons``): the time improvement of Eq. 16; the change in human errors per task from
    the baseline to the robot (``human_errors_change``, and in % of the baseline's); and, when
    the human's error probability I3 is known, Eq. 17's human-error reduction of the robot,
    which compares its error ratio with I3, not with the baseline. Every Monte Carlo figure also
    has its ``standard_error`` and its ``interval_95`` (:class:`~hrcopt.sim.result.Estimate`)."""
    from hrcopt.sim.result import (
        Estimate,
        estimate,
        human_error_reduction,
        human_error_reduction_estimate,
        time_improvement,
        time_improvement_estimate,
        uncertainty,
    )

    sets = [m if isinstance(m, PolicyTable) else scenario.metric_set(m) for m in (metric_sets or [scenario.metrics])]
    if len({m.name for m in sets}) != len(sets):
        raise ScenarioError(f"{scenario.source}: metric_sets: expected different metric sets to compare, "
                            f"got {[m.name for m in sets]}")
    measures = declared_measures(scenario)
    results: dict[str, dict[str, Any]] = {}
    if exact:
        for name, e in scenario.evaluate(sets, humans, (TIME, ERRORS, *measures), start=start).items():
            results[name] = {"mean": e.mean, "std": e.std, "min": None, "max": None, "human_errors": e.measures[ERRORS],
                             "error_ratio": e.error_ratio, "measures": {m: e.measures[m] for m in measures}}
    else:
        played = scenario.simulate(sets, games, seed, humans, measures, start=start)
        for name, g in played.items():
            mean, std, low, high = g.summary()
            figures = {"mean": estimate(g.time), "human_errors": estimate(g.errors), "error_ratio": estimate(g.error_ratios),
                       **{m: estimate(g.measures[m]) for m in measures}}
            results[name] = {"mean": mean, "std": std, "min": low, "max": high, "human_errors": figures["human_errors"].mean,
                             "error_ratio": figures["error_ratio"].mean, "measures": {m: figures[m].mean for m in measures},
                             **uncertainty(figures)}
    doc: dict[str, Any] = {
        "scenario": scenario.name, "units": scenario.task.units, "metrics": [m.name for m in sets],
        "start": scenario.start_state(start).describe(),
        "games": None if exact else games, "seed": None if exact else seed, "exact": exact,
        "over_iterations": {m: "max" if scenario.declared_metrics[m].largest else "sum" for m in measures}, "results": results,
        "comparisons": [],
    }
    doc["ties"] = {m.name: ties_document(scenario, m, humans) for m in sets}
    if len(sets) > 1:
        i3 = scenario.error_probability(humans)
        doc["error_probability"] = i3
        baseline = sets[-1].name
        for m in sets[:-1]:
            row: dict[str, Any] = {"robot": m.name, "baseline": baseline}
            first, second = results[m.name], results[baseline]
            if exact:
                change = first["human_errors"] - second["human_errors"]
                row["time_improvement"] = time_improvement(second["mean"], first["mean"])
                row["human_error_reduction"] = None if i3 is None else human_error_reduction(i3, first["error_ratio"])
                row["human_errors_change"] = change
                row["human_errors_change_pct"] = None if second["human_errors"] == 0 else change / second["human_errors"] * 100
            else:
                a, b = played[m.name], played[baseline]
                figures = {"time_improvement": time_improvement_estimate(a.time, b.time),
                           "human_errors_change": estimate(a.errors - b.errors)}  # paired games: their difference
                if i3 is not None:
                    figures["human_error_reduction"] = human_error_reduction_estimate(i3, a.error_ratios)
                if second["human_errors"] != 0:  # 100 (a / b - 1): Eq. 16's estimate on the errors, sign changed
                    fewer = time_improvement_estimate(a.errors, b.errors)
                    figures["human_errors_change_pct"] = Estimate(-fewer.mean, fewer.standard_error)
                row.update({k: e.mean for k, e in figures.items()})
                row.setdefault("human_error_reduction", None)
                row.setdefault("human_errors_change_pct", None)
                row.update(uncertainty(figures))
            doc["comparisons"].append(row)
    return doc


def ties_document(scenario: Scenario, robot: Any, humans: Mapping[str, Any] | None = None,
                  objective: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """The decisions of a robot (a metric set's, by name or object; a policy read; ``"optimal"``)
    that a tie decided, at every state legal play reaches (:meth:`Scenario.policy_table`):
    the state, the actions observed, the action, the value the tied actions share (Eq. 12's
    utility; the optimum's expected cost), the rule and each tied branch's exact value
    (``branch_value``: the task's expected time with that branch taken there; the cost)."""
    table = robot if isinstance(robot, PolicyTable) else scenario.policy_table(robot, humans, objective)
    rows = [{"state": dict(r.state), "observed": dict(r.observed), "action": r.action, table.value: r.values[r.action],
             "branch_value": table.branch_value, **(tie_document(r.tie) or {})} for r in table.ties]
    return sorted(rows, key=lambda row: (tuple(v for k, v in row["state"].items() if k != "done"), row["state"].get("done", 0)))


def optimize_document(scenario: Scenario, objective: Mapping[str, float] | None = None,
                      humans: Mapping[str, Any] | None = None, start: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The optimal robot (Bellman method, Eq. 8) for ``objective`` (metric -> eps, default
    the time to completion) as plain data: its action at every decision (the state at the
    iteration's start and the actions observed), and the exact expected time, std, human
    errors and cost (sum_m eps_m E[M_m]) of every metric set of the file and of the optimum, the
    task played from its first state or from ``start`` (a state as JSON)."""

    best = scenario.optimal(_objective(scenario, objective), humans)
    weights = dict(best.weights)
    measures = tuple(dict.fromkeys((TIME, ERRORS, *weights, *declared_measures(scenario))))
    results = scenario.evaluate(list(scenario.metric_sets), humans, measures, error_ratio=False, start=start)
    results["optimal"] = _evaluate_policy(scenario, best.policy, measures, humans, start)
    policy = [{"state": row["state"].describe(), "observed": row["observed"], "action": row["action"]}
              for row in best.decision_points()]
    policy.sort(key=lambda row: (tuple(v for k, v in row["state"].items() if k != "done"), row["state"]["done"]))
    ties = {name: ties_document(scenario, name, humans) for name in scenario.metric_sets}
    ties["optimal"] = ties_document(scenario, "optimal", humans, objective)
    return {
        "scenario": scenario.name, "units": scenario.task.units, "start": scenario.start_state(start).describe(),
        "objective": weights, "policy": policy,
        **_columns(results, weights), "bellman_residual": best.residual, "ties": ties,
    }

def compare_document(scenario: Scenario, metric_sets: Sequence[str] | None = None, weights: Mapping[str, float] | None = None,
                     humans: Mapping[str, Any] | None = None, policies: Sequence[PolicyTable] = (),
                     start: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The robots of ``metric_sets`` (names; ``"optimal"`` for the Bellman method's robot;
    default: every metric set of the file and the optimum) compared exactly. With
    ``weights`` (Eq. 7's eps, metric -> eps) every metric set becomes
    ``MetricSet.with_weights(weights)`` (the paper's central operation: its rules' terms
    take those weights) and the weights are the objective every robot is measured by and
    the optimum minimises; without, the objective is the time to completion. ``policies``
    (:meth:`Scenario.read_policy`) are robots too, played as written, before the optimum. The
    task is played from its first state or from ``start`` (a state as JSON)."""
    names = list(metric_sets or [*scenario.metric_sets, "optimal"])
    if len(set(names)) != len(names):
        raise ScenarioError(f"{scenario.source}: --metrics: expected each metric set once, got {names}")
    objective = _objective(scenario, weights)
    sets: list[Any] = []
    for name in names:
        if name == "optimal":
            continue
        metrics = scenario.metric_set(name)
        sets.append(weighted(scenario, metrics, weights) if weights else metrics)
    sets.extend(policies)
    if len({m.name for m in sets}) != len(sets):
        raise ScenarioError(f"{scenario.source}: --policy: expected robots of different names, got {[m.name for m in sets]}")
    measures = tuple(dict.fromkeys((TIME, ERRORS, *objective, *declared_measures(scenario))))
    results = scenario.evaluate(sets, humans, measures, error_ratio=False, start=start) if sets else {}
    if "optimal" in names:
        results["optimal"] = _evaluate_policy(scenario, scenario.optimal(objective, humans).policy, measures, humans, start)
    order = [m.name for m in sets] + (["optimal"] if "optimal" in names else [])
    return {"scenario": scenario.name, "units": scenario.task.units, "start": scenario.start_state(start).describe(),
            "weights": dict(weights) if weights else None,
            "objective": objective, "robots": order, **_columns({k: results[k] for k in order}, objective)}


def weighted(scenario: Scenario, metrics: MetricSet, weights: Mapping[str, float]) -> MetricSet:
    """``metrics`` with the ``--weights`` given (:meth:`MetricSet.with_weights`, Eq. 7): a weight
    on a metric that no term's rule reads is refused, naming the set and the metrics it reads."""
    try:
        return metrics.with_weights(dict(weights), measured_only=False)
    except HrcoptError as exc:
        raise ScenarioError(one_line(f"{scenario.source}: --weights: expected a weight on a metric a term of the set "
                                     f"reads; {exc}")) from None


def _evaluate_policy(scenario: Scenario, policy: Any, measures: Sequence[str], humans: Mapping[str, Any] | None,
                     start: Mapping[str, Any] | None) -> Any:
    """The exact evaluation of a policy of the task's table (the optimal robot's) from ``start``."""
    from hrcopt.sim.exact import evaluate

    table = scenario.task.table
    index = table.index[scenario.start_state(start)]
    return scenario.checked(lambda: evaluate(table, scenario.chance_probabilities(humans), policy, measures, start=index), ())


def declared_measures(scenario: Scenario) -> tuple[str, ...]:
    """The metrics the file declares (``[metrics.NAME]``): those the exact evaluator and the
    Monte Carlo measure for every robot, a game's value the sum of its iterations'
    (``over_iterations = "sum"``) or the largest (``"max"``, :attr:`Metric.largest`)."""
    return tuple(scenario.declared_metrics)


def _objective(scenario: Scenario, weights: Mapping[str, float] | None) -> dict[str, float]:
    """What a planning robot minimises (Eq. 8), metric -> eps (default: the time to completion);
    a metric that is not a sum over iterations is refused, saying why."""
    from hrcopt.sim.optimal import objective_weights

    try:
        return objective_weights(dict(weights) if weights else None, scenario.task)
    except HrcoptError as exc:
        raise ScenarioError(f"{scenario.source}: objective: expected metrics a planning robot can minimise ({exc})") from None


def _columns(results: Mapping[str, Any], weights: Mapping[str, float]) -> dict[str, dict[str, Any]]:
    """Per robot: the exact expected time, its std, the expected human errors, the expected value
    of every other metric measured (the objective's and the file's own), the expected cost
    sum_m eps_m E[M_m] of the objective and, with the optimum among them, the gap of each to it,
    (cost - optimal cost) / cost in percent."""
    cost = {k: float(sum(w * e.measures[m] for m, w in weights.items())) for k, e in results.items()}
    out: dict[str, dict[str, Any]] = {
        "expected_time": {k: e.mean for k, e in results.items()},
        "std_time": {k: e.std for k, e in results.items()},
        "expected_human_errors": {k: e.measures[ERRORS] for k, e in results.items()},
        "expected_metrics": {k: {m: v for m, v in e.measures.items() if m not in (TIME, ERRORS)} for k, e in results.items()},
        "expected_cost": cost,
    }
    if "optimal" in cost:
        out["gap_to_optimal_pct"] = {k: (c - cost["optimal"]) / c * 100.0 if c > 0 else 0.0 for k, c in cost.items()}
    return out


def solution_document(solution: Any) -> dict[str, Any]:
    """A strategy's Solution as plain data."""
    doc: dict[str, Any] = {"strategy": solution.strategy}
    doc["profile"] = solution.profile.as_dict() if solution.profile is not None else None
    doc["utilities"] = [round(float(u), 9) for u in solution.utilities]
    doc["alternatives"] = [p.as_dict() for p in solution.alternatives]
    mixed = getattr(solution, "mixed", None)
    if mixed:
        doc["mixed"] = [
            {"probabilities": {agent: dict(zip(labels, [round(float(x), 9) for x in probs])) for agent, labels, probs in eq.rows()},
             "utilities": [round(float(u), 9) for u in eq.utilities]}
            for eq in mixed
        ]
    return doc


__all__ = ["compare_document", "optimize_document", "run_document", "simulation_document", "solution_document", "weighted"]

"""The Bayes-adaptive robot on the assembly task's configurations (Sec. 5.4.3): one population
compared in full, or the gain over the posterior-mean robot on the paper's grid of populations.

A grid point (I1, I2, I3) of Sec. 5.4.3 becomes the population Dirichlet(1 + s (I1, I2, I3)):
the belief of a robot that started from the uniform prior and saw s actions of a human at that
point (the paper's grid has zeros, which a Dirichlet cannot have). Every value is the robot's
true value on its population (:mod:`hrcopt.sim.bayes_adaptive`), with its rigorous bracket
beside it; a gain is established only where the brackets separate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import paper_grid
from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.metrics import get_metric_set, metric_set_names
from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot, values_of_populations
from hrcopt.sim.bayes_population import compare_on_population, gain_established
from hrcopt.tasks.assembly import AssemblyTask, Durations

__all__ = ["gain_grid", "grid_population", "population_comparison"]


def _configurations(cubes: Sequence[int], ratios: Sequence[float], pass_times: Sequence[float], human_time: float = 15.0,
                    robot_pass_time: float = 0.0, last_slot_errors: bool = False):  # noqa: ANN202
    """The assembly tasks of Sec. 5.4.3: t_h = human_time (15 s), t_r = ratio x t_h, the passes;
    on the real puzzle's rules (no error on the last empty slot) unless ``last_slot_errors``
    (the paper's simulation model, Sec. 5.4)."""
    if not cubes or not ratios or not pass_times:
        raise InvalidGameError("give at least one cube count, one ratio and one pass time")
    for t in pass_times:
        for n in cubes:
            for k in ratios:
                yield {"cubes": int(n), "ratio": float(k), "human_pass_time": float(t)}, \
                    AssemblyTask(Durations.from_ratio(k, human_time).with_passes(t, robot_pass_time), int(n),
                                 last_slot_errors=last_slot_errors)


def grid_population(i1: float, i2: float, concentration: float) -> DirichletHuman:
    """Dirichlet(1 + s (I1, I2, I3)) (see the module docstring), its parameters rounded to 12
    decimals (1 + 10 x 0.7 is 8, not 8.000000000000002: the grid's points lie whole actions apart,
    which lets a configuration's populations share their belief states,
    :func:`~hrcopt.sim.bayes_adaptive.values_of_populations`)."""
    if not concentration >= 0:
        raise InvalidGameError(f"the concentration must be a number >= 0, got {concentration!r}")
    i3 = max(0.0, 1.0 - i1 - i2)
    return DirichletHuman(tuple(round(1.0 + concentration * x, 12) for x in (i1, i2, i3)))


def population_comparison(alpha: Sequence[float], cubes: Sequence[int], ratios: Sequence[float], pass_times: Sequence[float],
                          horizon: int, humans: int, rng: np.random.Generator,
                          log: Callable[[str], Any] | None = None, human_time: float = 15.0,
                          robot_pass_time: float = 0.0, last_slot_errors: bool = False) -> list[dict[str, Any]]:
    """Per configuration and robot: the Bayes-adaptive and posterior-mean robots' true values
    on their population with their brackets (and their values on P_H); over ``humans`` drawn from Dirichlet(``alpha``), each
    robot's mean expected time and regret with intervals
    (:meth:`~hrcopt.sim.bayes_population.PopulationComparison.summary`)."""
    prior = DirichletHuman(tuple(alpha))
    rows = []
    for labels, task in _configurations(cubes, ratios, pass_times, human_time, robot_pass_time, last_slot_errors):
        robot = BayesAdaptiveRobot(task, prior, horizon)
        comparison = compare_on_population(robot, humans, rng, labels, _planners(task))
        exact = {v.name: v for v in comparison.population}
        for row in comparison.summary():
            value = exact.get(row["robot"])
            row["population_value"] = None if value is None else value.value
            row["population_low"] = None if value is None else value.low
            row["population_high"] = None if value is None else value.high
            row["population_truncated"] = None if value is None else value.truncated
            row["gain_established"] = comparison.gain_established
            rows.append(row)
        if log is not None:
            log(f"{labels['cubes']} cubes, 1:{labels['ratio']:g}, {labels['human_pass_time']:g} s passes: "
                f"{comparison.gain_message()}")
    return rows


def _planners(task) -> dict:  # noqa: ANN001
    """The metric sets of ``task`` that plan on a model of the human (their rules read
    quantities, as C3's Eq. 15 does): compared knowing the human and on the population's mean."""
    out = {}
    for name in metric_set_names(task):
        try:
            metrics = get_metric_set(name, task)
            if metrics.quantities:
                out[name] = metrics
        except Exception:  # noqa: BLE001 - a set whose quantities this task cannot give: not compared
            continue
    return out


def gain_grid(cubes: Sequence[int], ratios: Sequence[float], pass_times: Sequence[float], concentration: float = 10.0,
              horizon: int = 60, models: Sequence[Any] | None = None, log: Callable[[str], Any] | None = None,
              human_time: float = 15.0, robot_pass_time: float = 0.0, last_slot_errors: bool = False,
              workers: int | None = None, cluster: str | None = None, timeout: float = 10.0) -> list[dict[str, Any]]:
    """For each configuration and grid point: the true values of the Bayes-adaptive and the
    posterior-mean robots on the point's population, the gain (s and %), whether it is
    established (the brackets separate), the brackets, and the values on P_H. The points of a
    configuration are solved together where their populations share belief states
    (:func:`~hrcopt.sim.bayes_adaptive.values_of_populations`: the paper's grid, all 65 in one set
    of layers). The configurations are solved in this process, on a local Dask cluster of
    ``workers`` processes, or on the Dask scheduler at ``cluster`` (:func:`hrcopt.sim.cluster.dask_map`):
    the same rows, in the same order, either way."""
    from hrcopt.sim.cluster import dask_map

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidGameError(f"workers must be an integer >= 1, got {workers!r}")
    if workers is not None and cluster is not None:
        raise InvalidGameError("give either workers (a local Dask cluster) or cluster (an existing scheduler), not both")
    models = list(paper_grid() if models is None else models)
    configs = list(_configurations(cubes, ratios, pass_times, human_time, robot_pass_time, last_slot_errors))
    parts: dict[int, list[dict[str, Any]]] = {}

    def done(i: int, part: list[dict[str, Any]]) -> None:
        parts[i] = part
        if log is not None:
            labels = configs[i][0]
            log(f"{labels['cubes']} cubes, 1:{labels['ratio']:g}, {labels['human_pass_time']:g} s passes: largest gain "
                f"{max(r['gain_pct'] for r in part):.3f} %, mean {np.mean([r['gain_pct'] for r in part]):.3f} %, "
                f"established at {sum(r['gain_established'] for r in part)} of {len(part)} points")

    arguments = (configs, models, concentration, horizon)
    if cluster is None and (workers is None or workers == 1 or len(configs) == 1):
        for i in range(len(configs)):
            done(i, _configuration_rows(i, *arguments))
    else:
        dask_map(_configuration_rows, list(range(len(configs))), arguments, workers, cluster, timeout, done)
    return [row for i in range(len(configs)) for row in parts[i]]


def _configuration_rows(i: int, configs: list, models: list, concentration: float, horizon: int) -> list[dict[str, Any]]:
    """The rows of :func:`gain_grid` for configuration ``i`` (in a worker process or not)."""
    labels, task = configs[i]
    rows = []
    priors = [grid_population(m.i1, m.i2, concentration) for m in models]
    for m, (bayes, pm) in zip(models, values_of_populations(task, priors, horizon)):
        gain = pm.value - bayes.value
        rows.append({**labels, "I1": m.i1, "I2": m.i2, "concentration": concentration, "horizon": horizon,
                     "bayes": bayes.value, "posterior_mean": pm.value, "gain_s": gain,
                     "gain_pct": 100 * gain / pm.value if pm.value > 0 else 0.0,
                     "gain_established": gain_established(bayes, pm),
                     "bayes_low": bayes.low, "bayes_high": bayes.high, "posterior_mean_low": pm.low, "posterior_mean_high": pm.high,
                     "bayes_truncated": bayes.truncated, "posterior_mean_truncated": pm.truncated})
    return rows

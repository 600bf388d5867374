"""The paper's grid study (Sec. 5.4.3) for any scenario file's task: the behaviour of one human
swept over a grid (by default the simplex of its actions in steps of 0.1: for three actions
and the puzzle's g, w, b the 65 (I1, I2) models of Sec. 5.4.3), the configurations (task
units x scales of the robots' durations, the paper's cubes x ratios t_r/t_h), and at every
point the robots of any number of metric sets and the optimal robot (Bellman method, Eq. 8),
exactly (:func:`~hrcopt.sim.exact.evaluate_batch`) and by the paired Monte Carlo of Sec. 5.4.4
(:func:`~hrcopt.sim.engine.paired_games`, every robot facing the same human draws), every Monte
Carlo figure with its standard error and 95 % interval (:mod:`hrcopt.sim.result`).

The result is one long table, a row per (configuration, point, robot): Eq. 16's time
improvement and Eq. 17's human-error reduction of every robot against the baseline (the last
metric set). Each configuration is one unit of work (in this process or on Dask, seeded from
(seed, units, scale, point): the same numbers however the work is split).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.humans.model import simplex_points
from hrcopt.progress import ProgressBar
from hrcopt.scenario.model import GridSpec, Scenario, one_line

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["GridConfiguration", "GridStudy", "OPTIMAL", "grid_configurations", "grid_points", "grid_robots", "swept_human",
           "probability_column", "run_grid"]

#: The name of the optimal robot's rows.
OPTIMAL = "optimal"


def probability_column(action: str) -> str:
    """The column of the probability of one of the swept human's actions: ``P(fasten)``."""
    return f"P({action})"


@dataclass(frozen=True)
class GridConfiguration:
    """One configuration of the grid: the task's ``units`` and the ``scale`` of the robots'
    durations (the paper's ratio t_r/t_h when the file's robot and human take the same time)."""

    units: int
    scale: float

    @property
    def label(self) -> str:
        return f"{self.units} units, robots' durations x{self.scale:g}"

    @property
    def slug(self) -> str:
        return f"units{self.units}_scale{self.scale:g}"


def swept_human(scenario: Scenario, spec: GridSpec):  # noqa: ANN202 - the swept human's Agent
    humans = [a for a in scenario.agents if a.kind == "human"]
    name = spec.human or (humans[0].name if humans else None)
    found = next((a for a in humans if a.name == name), None)
    if found is None:
        raise ScenarioError(f"{scenario.source}: grid.human: expected a human agent of the file "
                            f"({', '.join(a.name for a in humans) or 'none'}), got {name!r}")
    return found


def grid_points(scenario: Scenario, spec: GridSpec) -> list[dict[str, float]]:
    """The behaviours of the swept human: the spec's points, or the simplex of its actions (an
    action whose G is -1 in every case is an error, :func:`simplex_points`)."""
    human = swept_human(scenario, spec)
    if spec.points is not None:
        return [{a: float(dict(p).get(a, 0.0)) for a in human.action_names} for p in spec.points]
    errors = [a for a in human.action_names
              if scenario.constraint.progress[(human.name, a)] < 0 and not scenario.constraint.cases.get((human.name, a))]
    try:
        return [dict(p) for p in simplex_points(human.action_names, errors, spec.step)]
    except HrcoptError as exc:
        raise ScenarioError(f"{scenario.source}: grid.step: {exc}") from None


def grid_configurations(scenario: Scenario, spec: GridSpec) -> list[GridConfiguration]:
    """Units outer, scales inner (the file's units when the spec gives none)."""
    units = spec.units or (scenario.task.units,)
    return [GridConfiguration(u, float(k)) for u in units for k in spec.scales]


def grid_robots(scenario: Scenario, spec: GridSpec) -> tuple[list[str], str]:
    """(the robots' names in order, the baseline): the spec's metric sets, else the file's
    metric set and its ``[simulation]`` baseline, else every metric set of the file in order;
    the optimal robot before the baseline (the last one), if the spec asks for it."""
    names = list(spec.metrics or ())
    if not names:
        names = [scenario.metrics] + ([scenario.simulation.baseline] if scenario.simulation is not None else [])
        if len(names) == 1:
            names = list(scenario.metric_sets)
    if len(set(names)) != len(names) or OPTIMAL in names:
        raise ScenarioError(f"{scenario.source}: grid.metrics: expected different metric sets, none named {OPTIMAL!r}, "
                            f"got {names}")
    for n in names:
        scenario.metric_set(n)  # the file's error if unknown
    if len(names) < 2 and not spec.optimal:
        raise ScenarioError(f"{scenario.source}: grid.metrics: expected a robot to compare with the baseline {names[0]!r} "
                            "(another metric set, or the optimal robot)")
    robots = names[:-1] + ([OPTIMAL] if spec.optimal else []) + names[-1:]
    return robots, names[-1]


def configured(scenario: Scenario, spec: GridSpec, config: GridConfiguration) -> Scenario:
    """The file in one configuration: its units, the spec's durations, every robot action's
    duration times the scale (validated as the file is)."""
    base = scenario.with_parameters(durations=spec.durations) if spec.durations else scenario
    durations = {a.name: {x.name: x.duration * config.scale for x in a.actions} for a in base.agents if a.kind == "robot"}
    return base.with_parameters(units=config.units, durations=durations if config.scale != 1.0 else None)


def point_seed(seed: int, config: GridConfiguration, point: int) -> np.random.SeedSequence:
    """One point's seed sequence: keyed by (seed, units, scale, point index), not by where it runs."""
    return np.random.SeedSequence(seed, spawn_key=(config.units, round(config.scale * 1_000_000), point))


def configuration_rows(scenario: Scenario, spec: GridSpec, config: GridConfiguration, games: int | None,
                       seed: int) -> list[dict[str, Any]]:
    """Every row of one configuration: per point, per robot, the exact statistics and (``games``
    not None) the paired Monte Carlo's, with Eq. 16 and 17 against the baseline."""
    from hrcopt.humans import ActionDistribution
    from hrcopt.scenario.documents import declared_measures
    from hrcopt.sim.engine import paired_games
    from hrcopt.sim.exact import ERRORS, TIME, evaluate_batch
    from hrcopt.sim.result import (
        estimate,
        human_error_reduction,
        human_error_reduction_estimate,
        time_improvement,
        time_improvement_estimate,
    )

    s = configured(scenario, spec, config)
    human = swept_human(s, spec)
    robots, baseline = grid_robots(s, spec)
    measures = declared_measures(s)
    table = s.task.table
    rows: list[dict[str, Any]] = []
    for k, point in enumerate(grid_points(s, spec)):
        where = ", ".join(f"{probability_column(a)} = {v:g}" for a, v in point.items())
        humans = {human.name: ActionDistribution(point)}

        def solve(compute: Callable[[], Any], what: str) -> Any:
            try:
                return compute()
            except ScenarioError as exc:
                raise ScenarioError(one_line(f"{exc} [{config.label}, {where}, {what}]")) from None

        p = solve(lambda: s.chance_probabilities(humans), "the human's behaviour")
        def policy(robot: str) -> np.ndarray:
            return s.optimal(None, humans).policy if robot == OPTIMAL else s.policy(robot, humans)

        policies = [solve(partial(policy, r), r) for r in robots]
        exact = solve(lambda: s.checked(lambda: evaluate_batch(table, np.repeat(p[None], len(robots), axis=0),
                                                               np.stack(policies), (TIME, ERRORS, *measures), True),
                                        [s.metric_set(r) for r in robots if r != OPTIMAL]), "the exact evaluation")
        i3 = s.error_probability(humans)
        played = None
        if games is not None:
            played = solve(lambda: s.checked(lambda: paired_games(table, p, policies, games, point_seed(seed, config, k),
                                                                  measures), ()), "the Monte Carlo")
        last = robots.index(baseline)
        for j, robot in enumerate(robots):
            e = exact[j]
            row: dict[str, Any] = {"units": config.units, "scale": config.scale, "point": k,
                                   **{probability_column(a): v for a, v in point.items()},
                                   "error_probability": i3, "robot": robot, "baseline": baseline,
                                   "exact_mean": e.mean, "exact_std": e.std, "exact_iterations": e.iterations,
                                   "exact_human_errors": e.measures[ERRORS], "exact_error_ratio": e.error_ratio,
                                   **{f"exact_{m}": e.measures[m] for m in measures}}
            mine = j != last
            row["exact_time_improvement"] = time_improvement(exact[last].mean, e.mean) if mine else None
            row["exact_human_error_reduction"] = (human_error_reduction(i3, e.error_ratio)
                                                  if mine and i3 is not None else None)
            if played is not None:
                g = played[j]
                mean, std, low, high = g.summary()
                figures = {"mean": estimate(g.time), "human_errors": estimate(g.errors), "error_ratio": estimate(g.error_ratios),
                           **{m: estimate(g.measures[m]) for m in measures}}
                if mine:
                    figures["time_improvement"] = time_improvement_estimate(g.time, played[last].time)
                    if i3 is not None:
                        figures["human_error_reduction"] = human_error_reduction_estimate(i3, g.error_ratios)
                row.update({"games": games, "seed": seed})
                for name in ("mean", "human_errors", "error_ratio", *measures, "time_improvement", "human_error_reduction"):
                    found = figures.get(name)
                    low95, high95 = found.interval_95 if found is not None else (None, None)
                    row.update({f"mc_{name}": None if found is None else found.mean,
                                f"mc_{name}_se": None if found is None else found.standard_error,
                                f"mc_{name}_ci_low": low95, f"mc_{name}_ci_high": high95})
                    if name == "mean":  # the population std (ddof = 0), min and max of the published tables
                        row.update({"mc_std": std, "mc_min": low, "mc_max": high})
            rows.append(row)
    return rows


def _configuration_rows(config: GridConfiguration, document: Mapping[str, Any], source: str, spec: GridSpec,
                        games: int | None, seed: int) -> list[dict[str, Any]]:
    """:func:`configuration_rows` of the file given as its (extends-resolved) document: the unit
    of work sent to a Dask worker (a document pickles; a scenario's tables need not)."""
    from hrcopt.scenario.reader import parse_scenario

    return configuration_rows(parse_scenario(dict(document), source), spec, config, games, seed)


@dataclass(frozen=True)
class GridStudy:
    """A grid study's result: the long table (a row per configuration, point and robot), the
    spec it ran, the configurations, the swept human's actions, the robots, the baseline, the
    games (None: exact only) and its seed."""

    frame: pd.DataFrame
    scenario: str
    spec: GridSpec
    configurations: tuple[GridConfiguration, ...]
    human: str
    actions: tuple[str, ...]
    robots: tuple[str, ...]
    baseline: str
    games: int | None
    seed: int

    def document(self) -> dict[str, Any]:
        """What the study ran, as plain data (``grid.json`` beside the tables)."""
        return {"scenario": self.scenario, "human": self.human, "actions": list(self.actions), "robots": list(self.robots),
                "baseline": self.baseline, "games": self.games, "seed": self.seed, "step": self.spec.step,
                "units": [c.units for c in self.configurations], "scales": [c.scale for c in self.configurations],
                "durations": None if self.spec.durations is None else {a: dict(d) for a, d in self.spec.durations.items()},
                "points": int(self.frame["point"].max()) + 1 if len(self.frame) else 0}


def run_grid(scenario: Scenario, spec: GridSpec | None = None, games: int | None = 10_000, seed: int = 1,
             workers: int | None = None, cluster: str | None = None, timeout: float = 10.0,
             progress: bool | None = None) -> GridStudy:
    """The grid study of ``spec`` (default: the file's ``[grid]``, else the defaults of
    :class:`~hrcopt.scenario.model.GridSpec`) on the file's task: exact, and with ``games``
    paired games per point (None: exact only); in this process, on a local Dask cluster of
    ``workers`` processes or on the scheduler at ``cluster``."""
    import pandas as pd

    from hrcopt.sim.cluster import dask_map
    from hrcopt.sim.engine import check_games

    spec = spec or scenario.grid or GridSpec()
    if games is not None:
        games = check_games(games)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{scenario.source}: grid seed: expected a non-negative integer, got {seed!r}")
    if workers is not None and cluster is not None:
        raise ScenarioError("grid: give either workers (a local Dask cluster) or cluster (an existing scheduler), not both")
    human = swept_human(scenario, spec)
    spec = replace(spec, human=human.name)
    configs = tuple(grid_configurations(scenario, spec))
    robots, baseline = grid_robots(scenario, spec)
    grid_points(scenario, spec)  # a bad step fails before any work
    results: dict[GridConfiguration, list[dict[str, Any]]] = {}
    with ProgressBar(len(configs), progress, title="grid study") as bar:
        def done(config: GridConfiguration, rows: list[dict[str, Any]]) -> None:
            results[config] = rows
            bar.advance(config.label)

        if workers is None and cluster is None:
            for config in configs:
                done(config, configuration_rows(scenario, spec, config, games, seed))
        else:
            dask_map(_configuration_rows, configs, (dict(scenario.document), scenario.source, spec, games, seed),
                     workers, cluster, timeout, done)
    frame = pd.DataFrame([row for c in configs for row in results[c]])
    frame = frame.astype({c: float for c in frame.columns if frame[c].isna().all()})  # a figure no point has: NaN, not None
    return GridStudy(frame, scenario.name, spec, configs, human.name, human.action_names, tuple(robots), baseline, games, seed)

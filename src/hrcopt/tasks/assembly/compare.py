"""C1, C2, C3 and the optimal robot side by side, exactly, over the paper's grid (Sec. 5.4.3) of
the assembly task: the comparison study of the optimal robot (beyond the paper).

Times, standard deviations, expected human errors per task and Eq. 17's error ratio come from
the exact evaluator (:mod:`hrcopt.sim.exact`); the optimum from the Bellman method
(:mod:`hrcopt.sim.optimal`). Nothing here is sampled.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.methods.tabular import TaskTable
from hrcopt.sim.exact import Evaluation, evaluate_batch
from hrcopt.sim.optimal import TIME, OptimalRobot, objective_weights
from hrcopt.tasks.assembly.points import PAPER_CUBES, PAPER_RATIOS, assembly_table, case_policy, model_probabilities
from hrcopt.sim.result import human_error_reduction
from hrcopt.tasks.assembly.optimal import optimal_assembly_policy
from hrcopt.tasks.assembly import CORRECTIONS, MODEL_SET, PAPER_METRIC_SETS, Durations
from hrcopt.tasks.assembly.simulation import ReactionPolicy

__all__ = ["COMPARED", "PLANNERS", "Comparison", "Headline", "PointComparison", "adaptive_grid", "compare_config", "compare_grid", "compare_point", "headline",
           "human_error_reduction_vs_c1", "regret_by_length"]

COMPARED = ("C1", "C2", "C3", "optimal")
#: The planners of the adaptive robot in the paper's grid: C3 re-planned on its estimate, and the optimum.
PLANNERS = ("C3", "optimal")
HUMAN_ERRORS = "number_of_human_errors"


def human_error_reduction_vs_c1(c1_errors: float, errors: float) -> float:
    """The unbiased error metric next to Eq. 17: the reduction (%) of the expected number of
    human errors per task against C1, ``(E_C1[N_he] - E[N_he]) / E_C1[N_he] * 100``; 0 when C1
    expects none (I3 = 0). By Wald's identity E[N_he] = I3 * E[N_ha] under any policy: a robot
    reduces errors only by giving the human fewer turns."""
    return 0.0 if c1_errors <= 0 else (c1_errors - errors) / c1_errors * 100.0


@dataclass(frozen=True)
class Comparison:
    """One point of the grid: exact expected time (s), its std, expected human errors per task
    and Eq. 17's measured error ratio, for C1, C2, C3 and the optimum."""

    cubes: int
    ratio: float
    human_pass_time: float
    i1: float
    i2: float
    correction: str
    time: dict[str, float]
    std: dict[str, float]
    errors: dict[str, float]
    error_ratio: dict[str, float]
    c3_choice: str
    optimal_is_c3: bool
    state_dependent: bool
    policy: ReactionPolicy

    @property
    def i3(self) -> float:
        return max(0.0, 1.0 - (self.i1 + self.i2))

    @property
    def gap(self) -> float:
        """How much slower C3 is than the optimum, in % of C3's expected time."""
        return (self.time["C3"] - self.time["optimal"]) / self.time["C3"] * 100.0

    @property
    def gap_seconds(self) -> float:
        return self.time["C3"] - self.time["optimal"]

    def eq17(self, case: str) -> float:
        """Eq. 17 (percent) for ``case``'s games: (I3 - mean(N_he/N_ha)) / I3 * 100."""
        return human_error_reduction(self.i3, self.error_ratio[case])

    def row(self) -> dict[str, float | int | str | bool]:
        out: dict[str, float | int | str | bool] = {
            "cubes": self.cubes, "ratio": self.ratio, "human_pass_time": self.human_pass_time, "I1": self.i1,
            "I2": self.i2, "I3": round(self.i3, 10), "correction": self.correction, "c3_choice": self.c3_choice,
        }
        for case in COMPARED:
            out[f"time_{case}"] = self.time[case]
        for case in COMPARED:
            out[f"std_{case}"] = self.std[case]
        out["gap_C3_optimal_pct"] = self.gap
        out["gap_C3_optimal_s"] = self.gap_seconds
        out["time_improvement_C3_pct"] = (self.time["C1"] - self.time["C3"]) / self.time["C1"] * 100.0
        out["time_improvement_optimal_pct"] = (self.time["C1"] - self.time["optimal"]) / self.time["C1"] * 100.0
        for case in COMPARED:
            out[f"errors_{case}"] = self.errors[case]
        for case in ("C3", "optimal"):
            out[f"error_reduction_{case}_pct"] = human_error_reduction_vs_c1(self.errors["C1"], self.errors[case])
        for case in ("C1", "C3", "optimal"):
            out[f"eq17_{case}_pct"] = self.eq17(case)
        out["optimal_is_c3"] = self.optimal_is_c3
        out["state_dependent"] = self.state_dependent
        return out


def _reached_decisions(table: TaskTable, p: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """The decision nodes a game under ``slots`` reaches with positive probability from the
    initial state."""
    from hrcopt.sim.exact import _reachable, _transitions

    r = table.reach(table.edge_weights(p[None], slots[None]))
    states = _reachable(_transitions(table, r[:, table.leaves]))[0]
    d = table.decisions
    return d[(r[0, d] > 0) & states[table.node_state[d]]]


def _same_decisions(table: TaskTable, p: np.ndarray, first: np.ndarray, second: np.ndarray) -> bool:
    """True when two policies choose the same action wherever either one's games go: then they
    play the same games."""
    d = np.union1d(_reached_decisions(table, p, first), _reached_decisions(table, p, second))
    return bool(np.all(first[d] == second[d]))


def _state_dependent(table: TaskTable, p: np.ndarray, slots: np.ndarray) -> bool:
    """True when the policy answers the same human action differently in two states its games
    reach."""
    by_action: dict[str, set[str]] = {}
    for n in _reached_decisions(table, p, slots):
        human = table.turns[n].actions[0]
        by_action.setdefault(human, set()).add(table.legal[n][int(slots[n])])
    return any(len(v) > 1 for v in by_action.values())


def compare_config(cubes: int, ratio: float, human_pass_time: float = 0.0, models: Sequence[HumanModel] | None = None,
                   correction: str = "immediate", objective: Mapping[str, float] = TIME, error_ratio: bool = True) -> list[Comparison]:
    """C1, C2, C3 and the optimum (for ``objective``, time by default) on every human model of
    one configuration (the paper's 65 by default), exactly: times, standard deviations and
    expected human errors by the exact evaluator, Eq. 17's error ratio by its truncated sum
    (skipped with ``error_ratio=False``)."""
    if correction not in CORRECTIONS:
        raise InvalidGameError(f"unknown correction rule {correction!r}; expected one of {', '.join(CORRECTIONS)}")
    models = list(paper_grid() if models is None else models)
    if not models:
        raise InvalidGameError("compare_config needs at least one human model, got none")
    weights = objective_weights(objective)
    durations = Durations.from_ratio(ratio).with_passes(human=human_pass_time)
    table = assembly_table(cubes, durations, correction)
    p = model_probabilities(table, models)
    optimal = [optimal_assembly_policy(cubes, durations, m, weights, correction) for m in models]
    policies: dict[str, list[ReactionPolicy]] = {
        "C1": [case_policy("C1", cubes, durations)] * len(models),
        "C2": [case_policy("C2", cubes, durations)] * len(models),
        "C3": [case_policy("C3", cubes, durations, m) for m in models],
        "optimal": [o[0] for o in optimal],
    }
    slots = {k: np.stack([pol.slots(table) for pol in v]) for k, v in policies.items()}
    n = len(models)
    results = {k: evaluate_batch(table, p, slots[k], (HUMAN_ERRORS,), error_ratio=error_ratio and k != "C2")
               for k in COMPARED}
    out = []
    for i, m in enumerate(models):
        time = {k: results[k][i].mean for k in COMPARED}
        std = {k: results[k][i].std for k in COMPARED}
        errors = {k: results[k][i].measures[HUMAN_ERRORS] for k in COMPARED}
        nan = float("nan")
        ratios = {k: (results[k][i].error_ratio if error_ratio else nan) for k in ("C1", "C3", "optimal")}
        c3 = policies["C3"][i].reactions
        choice = "C2" if c3 == policies["C2"][i].reactions and c3 != policies["C1"][i].reactions else "C1"
        opt = slots["optimal"][i]
        out.append(Comparison(
            cubes, float(ratio), float(human_pass_time), m.i1, m.i2, correction, time, std, errors, ratios, choice,
            _same_decisions(table, p[i], slots["C3"][i], opt), _state_dependent(table, p[i], opt), policies["optimal"][i],
        ))
    assert len(out) == n
    return out


def compare_grid(cubes: Sequence[int] = PAPER_CUBES, ratios: Sequence[float] = PAPER_RATIOS,
                 pass_times: Sequence[float] = (0.0, 15.0), correction: str = "immediate", objective: Mapping[str, float] = TIME,
                 error_ratio: bool = True) -> list[Comparison]:
    """:func:`compare_config` over the paper's grid (Sec. 5.4.3: 2-5 cubes, ratios 1-5, 65
    humans) for each human pass time."""
    if not cubes or not ratios or not pass_times:
        raise InvalidGameError("the grid needs at least one cube count, one ratio and one pass time")
    return [row for t in pass_times for n in cubes for k in ratios
            for row in compare_config(n, k, t, None, correction, objective, error_ratio)]


@dataclass(frozen=True)
class Headline:
    """Largest and mean gap (%) of C3 to the optimum over a set of comparisons, and where the
    largest one is."""

    human_pass_time: float
    correction: str
    points: int
    largest_gap: float
    mean_gap: float
    improved_points: int
    worst: Comparison


def headline(comparisons: Sequence[Comparison]) -> list[Headline]:
    """One :class:`Headline` per (human pass time, correction rule)."""
    groups: dict[tuple[float, str], list[Comparison]] = {}
    for c in comparisons:
        groups.setdefault((c.human_pass_time, c.correction), []).append(c)
    out = []
    for (t, corr), rows in sorted(groups.items(), key=lambda kv: (CORRECTIONS.index(kv[0][1]), kv[0][0])):
        gaps = np.array([r.gap for r in rows])
        worst = rows[int(np.argmax(gaps))]
        out.append(Headline(t, corr, len(rows), float(gaps.max()), float(gaps.mean()), int((gaps > 1e-9).sum()), worst))
    return out


@dataclass(frozen=True, eq=False)
class PointComparison:
    """One human in one configuration, exactly: C1, C2, C3 and the optimum's expected time, std
    and human errors (``results``, by robot), the optimal robot itself and the reaction tables."""

    policies: dict[str, ReactionPolicy]
    results: dict[str, Evaluation]
    optimal: OptimalRobot

    @property
    def gap(self) -> float:
        """How much slower C3 is than the optimum, in % of C3's expected time."""
        return (self.results[MODEL_SET].mean - self.results["optimal"].mean) / self.results[MODEL_SET].mean * 100

    @property
    def model_set_reactions(self) -> dict[str, str] | None:
        """C3's reaction table (Eq. 15's choice between C1's and C2's)."""
        return self.policies[MODEL_SET].reactions


def compare_point(cubes: int, durations: Durations, model: HumanModel, objective: Mapping[str, float] = TIME,
                  correction: str = "immediate") -> PointComparison:
    """C1, C2, C3 and the optimum (for ``objective``) against one human, exactly (the exact
    evaluator, the expected number of human errors beside the time)."""
    policy, best = optimal_assembly_policy(cubes, durations, model, objective, correction)
    policies = {c: case_policy(c, cubes, durations, model) for c in PAPER_METRIC_SETS}
    policies["optimal"] = policy
    table = assembly_table(cubes, durations, correction)
    p = model_probabilities(table, [model])
    names = list(policies)
    results = dict(zip(names, evaluate_batch(table, np.repeat(p, len(names), axis=0),
                                             np.stack([policies[k].slots(table) for k in names]), (HUMAN_ERRORS,))))
    return PointComparison(policies, results, best)


def _assembly_adaptive(cubes: int, durations: Durations, planner: str, prior, resolution: float, correction: str):  # noqa: ANN001, ANN202
    from hrcopt.sim.adaptive import AdaptiveRobot
    from hrcopt.tasks.assembly import AssemblyTask

    return AdaptiveRobot(AssemblyTask(durations, cubes, correction), planner, prior, resolution)


def regret_by_length(durations: Durations, model: HumanModel, cubes: Sequence[int] = (5, 10, 20, 40),
                     planner: str = "optimal", prior=None, games: int = 1000, seed=1,  # noqa: ANN001
                     resolution: float = 0.01, correction: str = "immediate") -> list:
    """The adaptive robot's regret for puzzles of increasing length: a longer game gives the
    robot more observations of the human per decision, so the relative regret shrinks."""
    from hrcopt.sim.adaptive import simulate_adaptive

    out = []
    for k, n in enumerate(cubes):
        robot = _assembly_adaptive(n, durations, planner, prior, resolution, correction)
        labels = {"cubes": n, "ratio": durations.robot[0] / durations.human[0], "human_pass_time": durations.human[1]}
        out.append(simulate_adaptive(robot, model, games, np.random.SeedSequence([int(seed) if isinstance(seed, int) else 0, k]), labels))
    return out


def adaptive_grid(cubes: Sequence[int] = PAPER_CUBES, ratios: Sequence[float] = PAPER_RATIOS,
                  pass_times: Sequence[float] = (0.0, 15.0), planner: str = "optimal", prior=None,  # noqa: ANN001
                  games: int = 500, seed: int = 1, resolution: float = 0.01, correction: str = "immediate",
                  models: Sequence[HumanModel] | None = None, log=None) -> list:  # noqa: ANN001
    """The adaptive robot over the paper's grid (Monte Carlo, paired with its known-model
    counterpart). Each point is seeded from (seed, cubes, ratio, pass time, model index), so a
    point's numbers do not depend on the rest of the grid. One robot (and its plan cache) per
    configuration."""
    from hrcopt.sim.adaptive import simulate_adaptive
    from hrcopt.sim.engine import check_games

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidGameError(f"seed must be a non-negative integer, got {seed!r}")
    games = check_games(games)
    models = list(paper_grid() if models is None else models)
    out = []
    for t in pass_times:
        for n in cubes:
            for k in ratios:
                durations = Durations.from_ratio(k).with_passes(human=t)
                robot = _assembly_adaptive(n, durations, planner, prior, resolution, correction)
                labels = {"cubes": n, "ratio": float(k), "human_pass_time": float(t)}
                for i, m in enumerate(models):
                    ss = np.random.SeedSequence([int(seed), int(n), int(round(k * 1000)), int(round(t * 1000)), i])
                    out.append(simulate_adaptive(robot, m, games, ss, labels))
                if log is not None:
                    log(f"adaptive {planner}: {n} cubes, 1:{k:g}, {t:g} s passes done")
    return out

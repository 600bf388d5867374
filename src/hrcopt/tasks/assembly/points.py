"""The points of the paper's simulation study (Sec. 5.4): one human model (I1, I2) in one
configuration of the assembly task (cubes, durations), a robot (C3 by default) against a
baseline (C1 by default), by Monte Carlo (paired games) or exactly.

Everything runs on the generic engine (:mod:`hrcopt.sim.engine`, :mod:`hrcopt.sim.exact`) over
the assembly task in array form. The exact evaluator picks the task's closed form for the
paper's robots itself (:meth:`~hrcopt.tasks.assembly.task.AssemblyTask.exact_statistics`:
the same numbers). The paired Monte Carlo of two robots whose reactions are "progressive" (the
paper's C1, C2 and C3 robots) goes through the assembly's compiled kernel
(:mod:`hrcopt.tasks.assembly.simulation`), chosen here: it is equal to the generic engine in
distribution only, not game by game, so the generic engine does not pick it.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from hrcopt.core.memo import BoundedCache, register_cache
from hrcopt.core.utility import MetricSet
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.methods.tabular import TaskTable, tabulate
from hrcopt.metrics import get_metric_set
from hrcopt.sim.engine import as_generator, check_games, paired_games
from hrcopt.sim.exact import DEFAULT_TOL, error_ratio_moments, evaluate, evaluate_tables
from hrcopt.sim.result import PointResult, point_estimates
from hrcopt.tasks.assembly import AssemblyTask, Durations, check_cubes, robot
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS
from hrcopt.tasks.assembly.simulation import ReactionPolicy, moments, progressive_games, progressive_summary

__all__ = [
    "PAPER_CUBES", "PAPER_RATIOS", "assembly_table", "case_policy", "case_reactions", "exact_batch", "exact_error_ratio", "exact_error_ratio_std",
    "exact_point", "exact_time", "model_probabilities", "point_seed", "simulate_config", "simulate_point",
]


#: The paper's grid of configurations (Sec. 5.4.3): ratios t_r/t_h and puzzle sizes.
PAPER_RATIOS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
PAPER_CUBES = (2, 3, 4, 5)


def _check(cubes: object, durations: object, model: object) -> tuple[int, Durations, HumanModel]:
    cubes = check_cubes(cubes)
    if not isinstance(durations, Durations):
        raise InvalidGameError(f"durations must be a hrcopt.tasks.assembly.Durations, got {type(durations).__name__}")
    if not isinstance(model, HumanModel):
        raise InvalidGameError(f"model must be a hrcopt.tasks.assembly.HumanModel, got {type(model).__name__}")
    return cubes, durations, model


@lru_cache(maxsize=512)
def assembly_table(cubes: int, durations: Durations, correction: str = "immediate") -> TaskTable:
    """The assembly task of ``cubes`` cubes in array form (cached)."""
    return tabulate(AssemblyTask(durations, check_cubes(cubes), correction))


register_cache(assembly_table.cache_clear)


def model_probabilities(table: TaskTable, models: Sequence[HumanModel]) -> np.ndarray:
    """``p[b, n, k]``: the chance probabilities of the human models on the table
    (:meth:`~hrcopt.methods.tabular.TaskTable.chance_probabilities` of each model's
    ``action_probabilities``, all models at once: a model gives the same (I1, I2, I3) in every
    state, Sec. 5.4.1, so each chance node's row is the model's probabilities of its legal
    actions, normalised)."""
    return table.iid_probabilities([(m.i1, m.i2, m.i3) for m in models], HUMAN_ACTIONS)


@lru_cache(maxsize=4096)
def _case_reactions(metrics: MetricSet, durations: Durations, model: HumanModel | None) -> tuple[tuple[str, str], ...]:
    return tuple(robot(metrics, durations, model).reactions.items())


register_cache(_case_reactions.cache_clear)


def case_reactions(case: str | MetricSet, durations: Durations, model: HumanModel | None = None) -> dict[str, str]:
    """The reaction table of the framework's robot for a metric set (C1, C2, C3, any): the
    human model matters only to a metric set that reads quantities (Eq. 15); cached."""
    metrics = get_metric_set(case)
    return dict(_case_reactions(metrics, durations, model if metrics.quantities else None))


def case_policy(case: str | MetricSet, cubes: int, durations: Durations, model: HumanModel | None = None) -> ReactionPolicy:
    """The stationary policy of the framework's robot for a metric set (cached)."""
    metrics = get_metric_set(case)
    return _case_policy(metrics, check_cubes(cubes), durations, model if metrics.quantities else None)


@lru_cache(maxsize=65536)
def _case_policy(metrics: MetricSet, cubes: int, durations: Durations, model: HumanModel | None) -> ReactionPolicy:
    return ReactionPolicy.from_reactions(case_reactions(metrics, durations, model), cubes, metrics.name)


register_cache(_case_policy.cache_clear)


def _millis(t: float) -> int:
    return int(round(float(t) * 1000))


def point_seed(seed: int, cubes: int, durations: Durations, index: int) -> np.random.SeedSequence:
    """The SeedSequence of one point, keyed by (seed, cubes, durations, point index): the
    durations stand for the ratio (they are the ratio's t_h and t_r, in ms). A point's numbers
    depend on nothing else, so they are the same however the sweep is split across workers."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise InvalidGameError(f"seed must be a non-negative integer, got {seed!r}")
    key = [int(seed), int(cubes), *(_millis(t) for t in durations.human), *(_millis(t) for t in durations.robot), int(index)]
    if max(key) < 2**32:  # the same entropy words as the list's, mixed 4x faster from an array
        return np.random.SeedSequence(np.array(key, dtype=np.uint32))
    return np.random.SeedSequence(key)


def _fast(policy: ReactionPolicy) -> int | None:
    reactions = policy.progressive_reactions
    return None if reactions is None else reactions[0]


def simulate_point(cubes: int, durations: Durations, model: HumanModel, games: int = 10_000, seed=1,
                   policy: ReactionPolicy | None = None, baseline: ReactionPolicy | None = None,
                   compiled: bool | None = None, estimates: bool = False) -> PointResult:
    """Paired Monte Carlo of one point: ``policy`` (default: the framework's C3 robot for this
    human) against ``baseline`` (default: C1), ``games`` pairs, seeded by ``seed`` (int,
    SeedSequence or Generator). ``compiled``: the paper's robots' games by the compiled kernel
    or by numpy (:func:`~hrcopt.tasks.assembly.simulation.progressive_summary`; the same numbers).
    ``estimates``: keep the games to give every figure its standard error and 95 % interval
    (:func:`~hrcopt.sim.result.point_estimates`; the same figures)."""
    cubes, durations, model = _check(cubes, durations, model)
    games = check_games(games)
    rng = as_generator(seed)
    policy = case_policy("C3", cubes, durations, model) if policy is None else policy.with_cubes(cubes)
    baseline = case_policy("C1", cubes, durations) if baseline is None else baseline.with_cubes(cubes)
    ra, rb = _fast(policy), _fast(baseline)
    if ra is not None and rb is not None:
        if not estimates:
            first, second, ratio = progressive_summary(cubes, durations, model.as_array(), games, rng, ra, rb, compiled)
            return PointResult.from_stats(model.i1, model.i2, games, first, second, ratio)
        ta, tb, ratios = progressive_games(cubes, durations, model.as_array(), games, rng, ra, rb, compiled)
        first = moments(ta)
        return PointResult.from_stats(model.i1, model.i2, games, first, first if ra == rb else moments(tb),
                                      moments(ratios)[0], point_estimates(ta, tb, ratios, model.i3))
    table = assembly_table(cubes, durations, _correction(policy, baseline))
    p = table.chance_probabilities(model.action_probabilities)
    a, b = paired_games(table, p, [policy.slots(table), baseline.slots(table)], games, rng)
    found = point_estimates(a.time, b.time, a.error_ratios, model.i3) if estimates else None
    return PointResult.from_stats(model.i1, model.i2, games, a.summary(), b.summary(), a.error_ratio, found)


def _correction(*policies: ReactionPolicy) -> str:
    """The correction rule under which the reaction tables are legal: "immediate" when every
    table answers a human error on a clean board with c (a wrong cube then never stays: the
    boards with one are never seen at an iteration's start), else "deferred"."""
    return "immediate" if all(np.all(p.table[:, 0, 2] == 2) for p in policies) else "deferred"


def simulate_config(cubes: int, durations: Durations, models: Sequence[HumanModel] | None = None, games: int = 10_000,
                    seed: int = 1) -> list[PointResult]:
    """All points of a configuration (default: the paper's 65 models), C3 against C1, each
    seeded by :func:`point_seed` (seed, cubes, durations, point index)."""
    cubes = check_cubes(cubes)
    games = check_games(games)
    models = paper_grid() if models is None else tuple(models)
    if not models:
        raise InvalidGameError("the grid of human models is empty; expected at least one (I1, I2) point")
    return [simulate_point(cubes, durations, m, games, point_seed(seed, cubes, durations, k)) for k, m in enumerate(models)]


def exact_batch(cubes: Sequence[int], durations: Sequence[Durations], models: Sequence[HumanModel],
                policies: Sequence[ReactionPolicy] | None = None, baselines: Sequence[ReactionPolicy] | None = None,
                games: int | None = None, tol: float = DEFAULT_TOL, error_ratio: bool = True) -> list[PointResult]:
    """Exact :class:`PointResult` of many points at once (policies default to C3, baselines to
    C1), by the generic evaluator in one call over every configuration's table
    (:func:`hrcopt.sim.exact.evaluate_tables`); the task's specialisation of it takes the
    paper's robots (progressive reactions) in closed form, the points of one puzzle size
    together (:func:`~hrcopt.tasks.assembly.exact.table_statistics`)."""
    n = len(models)
    if not (len(cubes) == len(durations) == n) or n == 0:
        raise InvalidGameError("exact_batch needs as many cubes, durations and models, at least one each")
    checked: dict[tuple[type, object], int] = {}
    cubes = [checked[(type(c), c)] if (type(c), c) in checked else checked.setdefault((type(c), c), check_cubes(c))
             for c in cubes]
    if policies is None:
        c3 = get_metric_set("C3")
        reads = bool(c3.quantities)
        policies = [_case_policy(c3, c, d, m if reads else None) for c, d, m in zip(cubes, durations, models)]
    else:
        policies = list(policies)
    runs = _runs(cubes, durations)
    if baselines is None:
        c1 = get_metric_set("C1")
        baselines = []
        for c, d, start, end in runs:
            baselines += [_case_policy(c1, c, d, None)] * (end - start)
    else:
        baselines = list(baselines)
    if not (len(policies) == len(baselines) == n):
        raise InvalidGameError("exact_batch needs one policy and one baseline per point")
    distinct: dict[bytes, ReactionPolicy] = {}  # each distinct reaction table, in order of first appearance
    for a, b in zip(policies, baselines):
        distinct.setdefault(a.key, a)
        distinct.setdefault(b.key, b)
    number = {key: j for j, key in enumerate(distinct)}
    robots = list(distinct.values())
    pairs = np.array([(number[a.key], number[b.key]) for a, b in zip(policies, baselines)], dtype=np.int64).reshape(n, 2)
    immediate = np.array([_correction(r) == "immediate" for r in robots])[pairs].all(axis=1)
    groups: dict[tuple[int, Durations, str], list[np.ndarray]] = {}
    for c, d, start, end in runs:
        rule = immediate[start:end]
        for corr, ok in (("immediate", rule), ("deferred", ~rule)):
            if ok.any():
                groups.setdefault((c, d, corr), []).append(start + np.flatnonzero(ok))
    values = np.array([(m.i1, m.i2, m.i3) for m in models], dtype=float)
    jobs: list[tuple[TaskTable, np.ndarray, np.ndarray]] = []
    indices: list[np.ndarray] = []
    slot_of = np.zeros(len(robots), dtype=np.int64)  # a reaction table's row in a configuration's slots
    for (c, d, corr), parts in groups.items():
        table = assembly_table(c, d, corr)
        idx = parts[0] if len(parts) == 1 else np.concatenate(parts)
        p = table.iid_probabilities(values[idx], HUMAN_ACTIONS)
        pair = pairs[idx]
        used = sorted(set(pair.ravel().tolist()))
        slot_of[used] = range(len(used))
        slots = np.stack([_policy_slots(robots[j], c, d, corr) for j in used])[slot_of[pair]]
        jobs += [(table, p, slots[:, 0]), (table, p, slots[:, 1])]
        indices.append(idx)
    order = np.concatenate(indices)
    # every configuration's robot then baseline in one call of the generic evaluator
    evaluations = evaluate_tables(jobs, error_ratio=[error_ratio, False] * len(groups), tol=tol)
    mine, theirs = evaluations[::2], evaluations[1::2]  # the robots', the baselines'
    ratios = np.concatenate([e.error_ratio for e in mine]) if error_ratio else np.full(n, np.nan)
    results = PointResult.exact_many(values[order, 0], values[order, 1], games, np.concatenate([e.mean for e in mine]),
                                     np.concatenate([e.std for e in mine]), np.concatenate([e.mean for e in theirs]),
                                     np.concatenate([e.std for e in theirs]), ratios)
    out: list[PointResult | None] = [None] * n
    for i, result in zip(order.tolist(), results):
        out[i] = result
    return out  # type: ignore[return-value]


def _runs(cubes: Sequence[int], durations: Sequence[Durations]) -> list[tuple[int, Durations, int, int]]:
    """``(cubes, durations, start, end)`` of each run of consecutive points of one
    configuration (the points of a sweep come configuration by configuration)."""
    runs: list[list] = []
    last_c, last_d = None, None
    for i, (c, d) in enumerate(zip(cubes, durations)):
        if c != last_c or (d is not last_d and d != last_d):
            if runs:
                runs[-1][3] = i
            runs.append([c, d, i, len(cubes)])
            last_c, last_d = c, d
    return [tuple(r) for r in runs]  # type: ignore[misc]


def _policy_slots(policy: ReactionPolicy, cubes: int, durations: Durations, correction: str) -> np.ndarray:
    """:meth:`ReactionPolicy.slots` of ``policy`` for a puzzle of ``cubes`` on
    :func:`assembly_table`'s table, cached by value (its table's bytes; read-only)."""
    found = _SLOTS.get(k := (policy.key, cubes, durations, correction))  # the bytes give the table's size too
    if found is None:
        found = policy.with_cubes(cubes).slots(assembly_table(cubes, durations, correction))
        found.setflags(write=False)
        _SLOTS.put(k, found)
    return found


#: The slots of the reaction tables, by (table bytes, cubes, durations, correction).
_SLOTS = BoundedCache(4096)


def exact_point(cubes: int, durations: Durations, model: HumanModel, games: int | None = None,
                policy: ReactionPolicy | None = None, baseline: ReactionPolicy | None = None,
                tol: float = DEFAULT_TOL) -> PointResult:
    """The exact :class:`PointResult` of one point: C3 (or ``policy``) against C1 (or
    ``baseline``); min and max are None."""
    return exact_batch([cubes], [durations], [model], None if policy is None else [policy],
                       None if baseline is None else [baseline], games, tol)[0]


def _one(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None):
    cubes, durations, model = _check(cubes, durations, model)
    policy = case_policy("C3", cubes, durations, model) if policy is None else policy.with_cubes(cubes)
    table = assembly_table(cubes, durations, _correction(policy))
    return table, table.chance_probabilities(model.action_probabilities), policy.slots(table)


def exact_time(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None) -> tuple[float, float]:
    """Exact (mean, std) of the total task time (s) under ``policy`` (default: the C3 robot)."""
    result = evaluate(*_one(cubes, durations, model, policy))
    return result.mean, result.std


def exact_error_ratio(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None,
                      tol: float = DEFAULT_TOL) -> float:
    """Exact E[N_he / N_ha] per game (Eq. 17's measured error probability) under ``policy``
    (default: the C3 robot). The sum over game lengths stops when the probability that the
    game is still running is below ``tol`` (1e-12): the result is low by at most ``tol``."""
    table, p, slots = _one(cubes, durations, model, policy)
    return float(evaluate(table, p, slots, error_ratio=True, tol=tol).error_ratio)  # type: ignore[arg-type]


def exact_error_ratio_std(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None,
                          tol: float = DEFAULT_TOL) -> float:
    """The exact population std of the per-game N_he / N_ha (for sampling-error tolerances)."""
    return error_ratio_moments(*_one(cubes, durations, model, policy), tol=tol)[1]

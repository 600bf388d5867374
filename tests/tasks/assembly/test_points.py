"""The points of the paper's study (C3 against C1, Sec. 5.4) against the paper (Table 3,
Figure 4), the exact evaluator, and the generic engine that the assembly's compiled kernel
specialises. Tolerances come from the standard deviations (z = 4.5 standard errors: with ~150
comparisons in this file a false alarm has probability < 0.1 %)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.errors import HrcoptError, InvalidGameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.core import by_agent, play_task, replay
from hrcopt.tasks.assembly import ReactionPolicy, case_policy, exact_point, exact_time
from hrcopt.sim.engine import paired_games, reference_games
from hrcopt.tasks.assembly.points import assembly_table, exact_error_ratio_std, point_seed, simulate_config, simulate_point
from hrcopt.tasks.assembly import AssemblyTask, Durations, robot
from hrcopt.tasks.assembly.simulation import progressive_games

Z = 4.5
TABLE3 = Durations((20.0, 0.0, 20.0), (60.0, 20.0, 60.0))  # Sec. 5.3: the robot's wait takes 20 s


def test_table3_scenario_through_the_turn_loop():
    # Puzzle two (2 cubes), human b, g, g: C1 takes 160 s in 2 iterations, C2 140 s in 3.
    task = AssemblyTask(TABLE3, 2)
    c1 = play_task(task, by_agent({"human": replay({"human": "bgg"}), "robot": robot("C1", TABLE3).framework}))
    c2 = play_task(task, by_agent({"human": replay({"human": "bgg"}), "robot": robot("C2", TABLE3).framework}))
    assert (c1.time, [it.actions for it in c1.record.iterations]) == (160.0, [("b", "c"), ("g", "g")])
    assert (c2.time, [it.actions for it in c2.record.iterations]) == (140.0, [("b", "c"), ("g", "w"), ("g",)])


def test_figure4_utilities_drive_the_engine_policy():
    # Figure 4 (t_h = 20, t_r = 60, t = 80): human utilities +-4, robot +-1.33; the engine's
    # policy is the robot's best response to each human action on those utilities.
    d = Durations((20.0, 0.0, 20.0), (60.0, 0.0, 60.0))
    agent = robot("C1", d)
    assert agent.decide("g").utilities["g"] == pytest.approx(80 / 60)
    assert agent.decide("b").utilities["c"] == pytest.approx(80 / 60)
    assert agent.decide("b").utilities["g"] == pytest.approx(-80 / 60)
    policy = case_policy("C1", 3, d)
    for h in "gwb":
        u = agent.decide(h).utilities
        assert policy.reaction(0, False, h) == max(u, key=u.get)


@pytest.mark.parametrize("cubes,ratio", [(4, 5), (3, 3)])
def test_headline_points_are_deterministic(cubes, ratio):
    # I1 = 1: every game is the same; C3 (= C2) lets the human place every cube.
    p = simulate_point(cubes, Durations.from_ratio(ratio), HumanModel(1.0, 0.0), 1000, 7)
    assert p.c3_min == p.c3_max == 15.0 * cubes and p.c3_std == 0.0
    expected = {4: 66.66666666666667, 3: 40.0}[cubes]
    assert p.time_improvement == pytest.approx(expected)


def _random_points(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        cubes = int(rng.integers(1, 7))
        ratio = float(rng.choice([0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.5]))
        i1 = float(rng.integers(0, 21)) / 20
        i2 = float(rng.integers(0 if i1 > 0 else 1, 21 - int(i1 * 20))) / 20
        if i1 + i2 < 0.15:  # keep the games short enough
            i2 = 0.15
        yield cubes, Durations.from_ratio(ratio), HumanModel(i1, i2)


def _close(mc: float, exact: float, std: float, n: int) -> bool:
    return abs(mc - exact) <= Z * std / math.sqrt(n) + 1e-9


@pytest.mark.parametrize("case", range(30))
def test_fast_engine_agrees_with_exact(case):
    cubes, d, model = list(_random_points(30, 2024))[case]
    games = 20_000
    mc = simulate_point(cubes, d, model, games, point_seed(3, cubes, d, case))
    ex = exact_point(cubes, d, model)
    assert _close(mc.c3_mean, ex.c3_mean, ex.c3_std, games)
    assert _close(mc.c1_mean, ex.c1_mean, ex.c1_std, games)
    sd = exact_error_ratio_std(cubes, d, model)
    assert _close(mc.error_ratio, ex.error_ratio, sd, games)
    # the std estimate: its own standard error is at most sigma * sqrt((kurtosis - 1) / 4n); the
    # time is a sum of geometric-tailed terms, so allow a kurtosis up to 25 (checked loosely)
    assert abs(mc.c3_std - ex.c3_std) <= Z * ex.c3_std * math.sqrt(24 / (4 * games)) + 1e-9


def _random_state_policy(rng, cubes):
    while True:
        table = rng.integers(0, 3, size=(cubes, 2, 3))
        policy = ReactionPolicy(table, "random")
        try:
            exact_time(cubes, Durations.from_ratio(2), HumanModel(0.4, 0.3), policy)
        except InvalidGameError:
            continue
        return policy


@pytest.mark.parametrize("case", range(8))
def test_stepwise_engine_agrees_with_exact_for_state_dependent_policies(case):
    rng = np.random.default_rng(100 + case)
    cubes = int(rng.integers(1, 5))
    d = Durations.from_ratio(float(rng.choice([1.0, 2.0, 3.0])))
    model = HumanModel(0.4, 0.3)
    pol, base = _random_state_policy(rng, cubes), _random_state_policy(rng, cubes)
    games = 20_000
    mc = simulate_point(cubes, d, model, games, case, policy=pol, baseline=base)
    ex = exact_point(cubes, d, model, policy=pol, baseline=base)
    assert _close(mc.c3_mean, ex.c3_mean, ex.c3_std, games)
    assert _close(mc.c1_mean, ex.c1_mean, ex.c1_std, games)
    assert _close(mc.error_ratio, ex.error_ratio, exact_error_ratio_std(cubes, d, model, pol), games)


@pytest.mark.parametrize("cubes,ratio,i1,i2", [(4, 5, 0.5, 0.3), (2, 1, 0.3, 0.3), (3, 3, 0.8, 0.1)])
def test_the_compiled_kernel_agrees_with_the_generic_engine(cubes, ratio, i1, i2):
    """The kernel is a specialisation of the generic paired engine: same distribution (means
    within sampling error of each other and of the exact values)."""
    d, model, n = Durations.from_ratio(ratio), HumanModel(i1, i2), 20_000
    table = assembly_table(cubes, d)
    p = table.chance_probabilities(model.action_probabilities)
    c3, c1 = case_policy("C3", cubes, d, model), case_policy("C1", cubes, d)
    generic = paired_games(table, p, [c3.slots(table), c1.slots(table)], n, 11)
    fast = simulate_point(cubes, d, model, n, 12)
    for g, f_mean, f_std in ((generic[0], fast.c3_mean, fast.c3_std), (generic[1], fast.c1_mean, fast.c1_std)):
        mean, std, _, _ = g.summary()
        assert abs(mean - f_mean) <= Z * math.sqrt(std**2 / n + f_std**2 / n)
    sd = exact_error_ratio_std(cubes, d, model)
    assert abs(generic[0].error_ratio - fast.error_ratio) <= Z * sd * math.sqrt(2 / n)
    ex = exact_point(cubes, d, model)
    assert _close(generic[0].mean, ex.c3_mean, ex.c3_std, n) and _close(generic[1].mean, ex.c1_mean, ex.c1_std, n)


def test_paired_design_replays_the_human_stream():
    d, model = Durations.from_ratio(5), HumanModel(0.6, 0.2)
    r_g_c3 = case_policy("C3", 4, d, model).progressive_reactions[0]
    assert r_g_c3 == 1  # C3 = C2 here: g -> w
    t3, t1, _ = progressive_games(4, d, model.as_array(), 20_000, np.random.default_rng(0), r_g_c3, 0)
    # same human stream: strongly correlated times
    assert np.corrcoef(t3, t1)[0, 1] > 0.5
    # reference: game k of the C1 robot replays the human actions of game k of the C3 robot
    task = AssemblyTask(d, 4)
    c3, c1 = reference_games(task, [robot("C3", d, model).framework, robot("C1", d).framework], {"human": model}, 50, 5)
    for a, b in zip(c3, c1):
        first, second = a.actions_of("human"), b.actions_of("human")
        k = min(len(first), len(second))
        assert first[:k] == second[:k]


def test_identical_policies_give_zero_improvement_exactly():
    p = simulate_point(3, Durations.from_ratio(2), HumanModel(0.2, 0.2), 5000, 1)  # C3 = C1 here
    assert p.time_improvement == 0.0 and p.c3_mean == p.c1_mean and p.c3_max == p.c1_max


def test_same_seed_same_numbers_and_seeds_matter():
    d = Durations.from_ratio(3)
    a = simulate_config(3, d, games=500, seed=4)
    b = simulate_config(3, d, games=500, seed=4)
    c = simulate_config(3, d, games=500, seed=5)
    assert a == b and a != c


@pytest.mark.parametrize("seed", [0, 1, 2**32 - 1, 2**32, 2**70 + 5])
def test_a_points_seed_is_the_sequence_of_its_key(seed):
    """point_seed is SeedSequence([seed, cubes, t_h in ms, t_r in ms, index]) (what every
    published Monte Carlo number was drawn with), whatever form the entropy is passed in."""
    d = Durations((20, 0, 20), (60, 20, 60))
    reference = np.random.SeedSequence([seed, 4, 20000, 0, 20000, 60000, 20000, 60000, 7])
    got = point_seed(seed, 4, d, 7)
    assert np.array_equal(got.generate_state(8), reference.generate_state(8))
    assert np.array_equal(np.random.default_rng(got).random(4), np.random.default_rng(reference).random(4))


def test_error_reduction_is_zero_when_i3_is_zero():
    p = simulate_point(4, Durations.from_ratio(5), HumanModel(0.7, 0.3), 2000, 1)
    assert p.human_error_reduction == 0.0 and p.error_ratio == 0.0


@pytest.mark.parametrize("kwargs,match", [
    ({"games": 0}, "games must be an integer >= 1"),
    ({"cubes": 0}, "cubes must be an integer >= 1"),
    ({"seed": -3}, "seed must be"),
])
def test_bad_input(kwargs, match):
    args = {"cubes": 3, "durations": Durations.from_ratio(2), "model": HumanModel(0.3, 0.3), "games": 10, "seed": 1}
    args.update(kwargs)
    with pytest.raises(HrcoptError, match=match):
        simulate_point(**args)


def test_bad_models_and_durations():
    with pytest.raises(HrcoptError, match="I1 \\+ I2 must be <= 1"):
        HumanModel(0.7, 0.6)
    with pytest.raises(HrcoptError, match="ratio"):
        Durations.from_ratio(0)
    with pytest.raises(HrcoptError):
        Durations((-1, 0, 15), (15, 0, 15))


def test_a_batch_of_interleaved_points_gives_each_point_its_own_result():
    # exact_batch groups the points by configuration and correction rule (runs of consecutive
    # points, then one table each): points of two configurations in turn, one with a robot that
    # leaves a wrong cube (corrections deferred, the generic path), get what each gets alone
    from hrcopt.tasks.assembly.points import exact_batch

    patient = np.zeros((3, 2, 3), dtype=int)
    patient[:, 0, 2], patient[:, 1, 2] = 1, 2  # b on a clean board -> wait, then correct
    patient = ReactionPolicy(patient, "patient")
    d2, d5 = Durations.from_ratio(2), Durations.from_ratio(5)
    points = [(3, d2, HumanModel(0.5, 0.2), None), (4, d5, HumanModel(0.3, 0.3), None), (3, d2, HumanModel(0.6, 0.1), patient),
              (4, d5, HumanModel(0.1, 0.8), None), (3, d2, HumanModel(0.2, 0.2), None)]
    batch = exact_batch([c for c, _, _, _ in points], [d for _, d, _, _ in points], [m for _, _, m, _ in points],
                        [case_policy("C3", c, d, m) if p is None else p for c, d, m, p in points],
                        [case_policy("C1", c, d) for c, d, _, _ in points])
    for (c, d, m, p), got in zip(points, batch):
        alone = exact_point(c, d, m, policy=p)
        assert (got.i1, got.i2) == (m.i1, m.i2)
        assert (got.c3_mean, got.c3_std, got.c1_mean, got.c1_std, got.error_ratio) == pytest.approx(
            (alone.c3_mean, alone.c3_std, alone.c1_mean, alone.c1_std, alone.error_ratio), rel=1e-12, abs=1e-12)
    assert batch[2].c3_mean != pytest.approx(exact_point(3, d2, HumanModel(0.6, 0.1)).c3_mean)  # the patient robot is not C3


@pytest.mark.parametrize("compiled", [False, True])
def test_a_point_with_its_estimates_has_the_same_figures_by_either_kernel(compiled):
    d, model = Durations.from_ratio(3.0), HumanModel(0.4, 0.3)
    plain = simulate_point(3, d, model, 2000, 11, compiled=compiled)
    kept = simulate_point(3, d, model, 2000, 11, compiled=compiled, estimates=True)
    assert kept.row()["c3_mean"] == plain.c3_mean and kept.time_improvement == plain.time_improvement
    assert (kept.c3_std, kept.c1_max, kept.error_ratio) == (plain.c3_std, plain.c1_max, plain.error_ratio)
    numpy_games = simulate_point(3, d, model, 2000, 11, compiled=False, estimates=True)
    assert kept.estimates == pytest.approx(numpy_games.estimates)
    assert kept.estimates["time_improvement"].mean == pytest.approx(plain.time_improvement)
    assert kept.estimates["c3_mean"].standard_error > 0 and plain.estimates is None

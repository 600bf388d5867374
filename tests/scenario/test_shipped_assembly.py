"""The shipped assembly scenario files, played through the generic engine as multi-turn tasks,
equal the built-in puzzle on the paper's grid (2-5 cubes x ratios 1, 1.5, 2, 3, 4, 5 x the 65
human models of Sec. 5.4.3): the exact evaluator to 1e-9 (against
:func:`hrcopt.tasks.assembly.points.exact_batch`), the Monte Carlo game by game against the generic engine
on the built-in task and within sampling error of the paper study's compiled kernel, and the
optimal policy of the Bellman method identical state by state (against
:func:`hrcopt.tasks.assembly.optimal.optimal_assembly_policy`)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.methods.tabular import tabulate
from hrcopt.scenario import load_scenario
from hrcopt.sim.engine import paired_games
from hrcopt.sim.exact import evaluate_batch
from hrcopt.tasks.assembly.optimal import optimal_assembly_policy
from hrcopt.tasks.assembly.points import PAPER_CUBES, PAPER_RATIOS, assembly_table, case_policy, exact_batch, simulate_point
from hrcopt.tasks.assembly import AssemblyTeamTask, Durations
from hrcopt.tasks.decisions import FrameworkRobot
from tests.scenario.helpers import at_ratio

CASES = ("C1", "C2", "C3")
GRID = [(c, k) for c in PAPER_CUBES for k in PAPER_RATIOS]
TOL = 1e-9


@pytest.fixture(scope="module")
def files():
    return {case: load_scenario(f"assembly_{case.lower()}") for case in CASES}


def scenario_exact(scenario, case: str, models) -> list:
    """The file's robot under ``case`` for each human model, exactly, in one batched solve."""
    table = scenario.task.table
    p = np.stack([scenario.chance_probabilities({"human": m}) for m in models])
    if scenario.metric_set(case).quantities:  # C3 reads Eq. 15: its policy depends on the human
        policies = np.stack([scenario.policy(case, {"human": m}) for m in models])
    else:
        policies = np.repeat(scenario.policy(case)[None], len(models), axis=0)
    return evaluate_batch(table, p, policies, error_ratio=True)


def worst_exact_gap(files, cubes: int, ratio: float, models) -> float:
    durations = Durations.from_ratio(ratio)
    worst = 0.0
    for case in CASES:
        s = at_ratio(files[case], ratio, cubes)
        ours = scenario_exact(s, case, models)
        theirs = exact_batch([cubes] * len(models), [durations] * len(models), list(models),
                             [case_policy(case, cubes, durations, m) for m in models],
                             [case_policy("C1", cubes, durations)] * len(models))
        for a, b in zip(ours, theirs):
            worst = max(worst, abs(a.mean - b.c3_mean), abs(a.std - b.c3_std), abs(a.error_ratio - b.error_ratio))
    return worst


def test_exact_equals_the_builtin_on_one_configuration_of_the_grid(files):
    assert worst_exact_gap(files, 3, 3.0, paper_grid()) <= TOL


@pytest.mark.slow
def test_exact_equals_the_builtin_on_the_whole_grid(files):
    """24 configurations x 65 models x C1, C2, C3: mean, std and Eq. 17's error ratio."""
    assert max(worst_exact_gap(files, c, k, paper_grid()) for c, k in GRID) <= TOL


# -- the optimal policy ----------------------------------------------------------------------------
def same_optimal_policy(scenario, cubes: int, durations: Durations, model: HumanModel, objective=None,
                        correction: str = "immediate") -> int:
    """The file's optimal robot and the built-in one choose the same action at every decision
    (a board with its cubes placed and wrong cube, and the human's action); returns the number
    of decisions compared."""
    _, builtin = optimal_assembly_policy(cubes, durations, model, objective, correction)
    ours = scenario.optimal(objective, {"human": model})
    assert ours.expected_cost == pytest.approx(builtin.expected_cost, rel=1e-12, abs=1e-9)
    table, theirs = ours.table, builtin.table
    assert table.decisions.size == theirs.decisions.size
    for n in theirs.decisions:
        turn = theirs.turns[n]
        state = scenario.task.state(turn.start.placed, ["wrong_cube"] if turn.start.wrong else [])
        m = table.node(state, turn.actions)
        assert table.legal[m] == theirs.legal[n]
        assert table.legal[m][ours.policy[m]] == theirs.legal[n][builtin.policy[n]], (state, turn.actions)
    return int(theirs.decisions.size)


@pytest.mark.parametrize("cubes, ratio, point", [(2, 5.0, 9), (3, 3.0, 30), (4, 1.5, 52), (5, 5.0, 14), (4, 2.0, 64)])
def test_optimal_policy_identical_on_points_of_the_grid(files, cubes, ratio, point):
    s = at_ratio(files["C1"], ratio, cubes)
    assert same_optimal_policy(s, cubes, Durations.from_ratio(ratio), paper_grid()[point]) > 0


@pytest.mark.parametrize("objective", [{"number_of_human_errors": 1.0, "time_to_completion": 0.1}, "C3"])
def test_optimal_policy_identical_for_other_objectives(files, objective):
    model = paper_grid()[23]
    s = at_ratio(files["C3"], 4.0, 3).with_behaviour("human", model.probabilities)
    weights = s.metric_set("C3").weights if objective == "C3" else objective
    assert same_optimal_policy(s, 3, Durations.from_ratio(4.0), model, weights) > 0


@pytest.mark.slow
def test_optimal_policy_identical_on_the_whole_grid(files):
    compared = 0
    for cubes, ratio in GRID:
        s = at_ratio(files["C1"], ratio, cubes)
        for model in paper_grid():
            compared += same_optimal_policy(s, cubes, Durations.from_ratio(ratio), model)
    assert compared > 1560 * 6


def test_deferred_corrections_are_the_file_without_its_legality():
    """Without [task.legal] every action stays legal: the built-in task's "deferred" rule, whose
    optimal robot may leave a wrong cube for later."""
    import copy

    from hrcopt.scenario import parse_scenario

    base = files_doc = copy.deepcopy(dict(load_scenario("assembly_c1").document))
    del files_doc["task"]["legal"]
    s = at_ratio(parse_scenario(base, "deferred.toml"), 5.0, 3)
    for point in (3, 30, 60):
        same_optimal_policy(s, 3, Durations.from_ratio(5.0), paper_grid()[point], correction="deferred")


# -- Monte Carlo ----------------------------------------------------------------------------------
MC_POINTS = [(2, 1.0, 0), (3, 3.0, 27), (4, 5.0, 40), (5, 1.5, 60), (3, 2.0, 45)]


@pytest.mark.parametrize("cubes, ratio, point", MC_POINTS)
def test_monte_carlo_game_by_game_equals_the_generic_engine_on_the_builtin_task(files, cubes, ratio, point):
    """The same seed, the same human streams: the file's games are the built-in task's games."""
    model = paper_grid()[point]
    durations = Durations.from_ratio(ratio)
    s = at_ratio(files["C3"], ratio, cubes)
    ours = s.simulate(["C3", "C1"], 500, 11, {"human": model})
    table = assembly_table(cubes, durations)
    p = table.chance_probabilities(model.action_probabilities)
    slots = [case_policy(c, cubes, durations, model).slots(table) for c in ("C3", "C1")]
    theirs = paired_games(table, p, slots, 500, 11)
    for name, other in zip(("C3", "C1"), theirs):
        assert np.array_equal(ours[name].time, other.time)
        assert np.array_equal(ours[name].errors, other.errors)


@pytest.mark.parametrize("cubes, ratio, point", MC_POINTS)
def test_monte_carlo_within_sampling_error_of_the_paper_kernel(files, cubes, ratio, point):
    """Against the compiled kernel of the paper's study (other random numbers): the means differ
    by less than 4 standard errors of the difference (std from the exact evaluator)."""
    model = paper_grid()[point]
    durations = Durations.from_ratio(ratio)
    games = 4000
    s = at_ratio(files["C3"], ratio, cubes)
    ours = s.simulate(["C3", "C1"], games, 5, {"human": model})
    kernel = simulate_point(cubes, durations, model, games, 6)
    exact = s.evaluate(["C3", "C1"], {"human": model})
    for name, mean in (("C3", kernel.c3_mean), ("C1", kernel.c1_mean)):
        se = exact[name].std * np.sqrt(2.0 / games)
        assert abs(ours[name].mean - mean) <= 4 * se + 1e-9, (name, ours[name].mean, mean, se)
        assert abs(ours[name].mean - exact[name].mean) <= 4 * exact[name].std / np.sqrt(games) + 1e-9


# -- two humans and a robot -------------------------------------------------------------------------
def test_team_file_under_c1_equals_the_builtin_team_task():
    """assembly_team.toml played to completion: C1's robot corrects every error at once, so the
    file's deferred corrections and its Table 2 that also looks at the board change nothing: the
    exact time equals the built-in team task's (two humans and a robot) for the file's humans."""
    from hrcopt.metrics import C1

    s = load_scenario("assembly_team")
    builtin = AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), 4)
    humans = s.humans()
    table = tabulate(builtin)
    p = table.chance_probabilities(lambda state, agent: humans[agent.name].action_probabilities(state, agent))
    theirs = evaluate_batch(table, p, table.policy_from(FrameworkRobot(C1)), error_ratio=True)[0]
    ours = s.evaluate(["C1"])["C1"]
    assert abs(ours.mean - theirs.mean) <= TOL and abs(ours.std - theirs.std) <= TOL
    assert abs(ours.error_ratio - theirs.error_ratio) <= TOL


def test_team_file_under_c2_leaves_a_wrong_cube_to_faster_humans():
    """C2 (Eq. 13) among three agents: after human 1 errs and human 2 places a cube faster, the
    robot waits and the wrong cube stays; when both humans then pass, it corrects it."""
    s = load_scenario("assembly_team")
    table = s.task.table
    slots = s.policy("C2")
    chosen = {(table.turns[n].start, table.turns[n].actions): table.legal[n][slots[n]] for n in table.decisions}
    start, wrong = s.task.state(1), s.task.state(1, ["wrong_cube"])
    assert chosen[(start, ("b", "g"))] == "w"
    assert chosen[(wrong, ("w", "w"))] == "c" and chosen[(wrong, ("g", "w"))] == "w"
    times = s.evaluate(["C1", "C2"])
    assert all(np.isfinite(e.mean) for e in times.values())

"""The adaptive robot: a Dirichlet human model feeding C3's choice and the optimal solver turn
by turn, its vectorized simulation against the per-game reference, and its regret."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.sim.adaptive import AdaptiveRobot, play_adaptive_game, reference_stream, simulate_adaptive
from hrcopt.tasks.assembly.compare import regret_by_length
from hrcopt.tasks.assembly.optimal import optimal_assembly_policy
from hrcopt.tasks.assembly.points import case_policy, exact_time
from hrcopt.tasks.assembly import AssemblyTask, Durations

D15 = Durations.from_ratio(3).with_passes(human=15)


def task(cubes: int, durations: Durations = D15) -> AssemblyTask:
    return AssemblyTask(durations, cubes)


def test_bad_robots_raise_our_errors():
    with pytest.raises(UnknownNameError, match="C9"):
        AdaptiveRobot(task(3), "C9")
    with pytest.raises(InvalidGameError, match="counts"):
        AdaptiveRobot(task(3), prior=DirichletHuman().update("g"))
    with pytest.raises(InvalidGameError, match="ended"):
        play_adaptive_game(AdaptiveRobot(task(3)), ["w"])


@pytest.mark.parametrize("planner", ["C3", "optimal"])
def test_vectorized_games_equal_the_reference_loop_game_by_game(planner):
    model = HumanModel(0.4, 0.3)
    robot = AdaptiveRobot(task(4), planner)
    result = simulate_adaptive(robot, model, games=200, seed=11)
    streams = reference_stream(model, robot.agent, 200, 11, int(result.adaptive.actions.max()) + 1)
    for g in range(200):
        game = play_adaptive_game(robot, streams[g])
        assert game.time == pytest.approx(result.adaptive.time[g])
        assert game.errors == result.adaptive.errors[g]
        assert len(game.human_actions) == result.adaptive.actions[g]


def test_the_known_model_robot_in_the_same_engine_matches_the_exact_evaluator():
    model = HumanModel(0.5, 0.2)
    result = simulate_adaptive(AdaptiveRobot(task(5), "optimal"), model, games=4000, seed=5)
    mean, std = exact_time(5, D15, model, optimal_assembly_policy(5, D15, model)[0])
    assert result.known_exact == pytest.approx(mean)
    assert result.known.mean == pytest.approx(mean, abs=4 * std / np.sqrt(4000))


@pytest.mark.parametrize("planner", ["C3", "optimal"])
def test_a_robot_told_the_human_has_no_regret(planner):
    """A prior worth a million actions at the true human: the adaptive robot is the known one."""
    model = HumanModel(0.6, 0.3)
    prior = DirichletHuman.from_prior_mean(model, 1e6)
    result = simulate_adaptive(AdaptiveRobot(task(4, Durations.from_ratio(5)), planner, prior), model, games=300, seed=2)
    assert result.regret == 0.0
    assert np.array_equal(result.adaptive.time, result.known.time)


def test_adaptive_c3_reacts_like_c3_of_its_estimate():
    from hrcopt.core import Turn

    robot = AdaptiveRobot(task(3, Durations.from_ratio(5)), "C3")
    belief = DirichletHuman().observe("g" * 20)
    estimate = belief.model(0.01)
    expected = case_policy("C3", 3, Durations.from_ratio(5), estimate).reactions
    after_g = Turn.begin(robot.task.initial_state()).play("g")
    assert robot.react(belief, after_g) == expected["g"] == "w"
    believes_errors = DirichletHuman().observe("b" * 20 + "g")
    assert robot.react(believes_errors, after_g) == "g"  # C1 for an error-prone human


@pytest.mark.parametrize("planner", ["C3", pytest.param("optimal", marks=pytest.mark.slow)])  # optimal: about 27 s
def test_regret_shrinks_relative_to_the_task_as_games_lengthen(planner):
    """The adaptive robot's mean time approaches the known-model robot's: relative regret at
    40 cubes is well below that at 5 cubes (Dirichlet(1, 1, 1) prior, 15 s passes, 1:3)."""
    model = HumanModel(0.7, 0.2)
    short, long_ = regret_by_length(D15, model, (5, 40), planner, games=400, seed=7)
    assert short.regret > 0  # learning costs something
    assert long_.relative_regret < 0.6 * short.relative_regret
    assert long_.row()["relative_regret_pct"] == pytest.approx(100 * long_.relative_regret)
    for r in (short, long_):
        assert abs(r.regret_se) > 0 and r.games == 400


def test_cli_regret_reports_rows_per_length():
    from tests.conftest import cli_json, run_cli

    doc = cli_json("regret", "--i1", "0.7", "--i2", "0.2", "--cubes", "3,6", "--games", "50", "--planner", "C3")
    assert [r["cubes"] for r in doc["rows"]] == [3, 6]
    assert all(r["planner"] == "C3" and r["games"] == 50 for r in doc["rows"])
    bad = run_cli("regret", "--i1", "0.7", "--i2", "0.2", "--prior", "1,0,1")
    assert bad.returncode == 2 and "alpha_w" in bad.stderr

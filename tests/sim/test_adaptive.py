"""The adaptive robot (issue 6): a Dirichlet human model feeding C3's choice and the optimal
solver turn by turn, its vectorized simulation against the per-game reference, and its regret."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import InvalidGameError, InvalidProbabilityError, UnknownActionError, UnknownNameError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.humans.bayesian import DirichletHuman, model_of_key, rounded_key
from hrcopt.sim.adaptive import AdaptiveRobot, HumanStream, play_adaptive_game, regret_by_length, simulate_adaptive
from hrcopt.sim.exact import exact_time
from hrcopt.sim.optimal import pass_durations, solve
from hrcopt.sim.policy import case_policy
from hrcopt.tasks.assembly import Durations

D15 = pass_durations(Durations.from_ratio(3), 15)


def test_dirichlet_posterior_mean_and_update():
    belief = DirichletHuman((1, 1, 1))
    assert np.allclose(belief.mean, [1 / 3] * 3)
    belief = belief.observe("ggwb")
    assert belief.counts == (2, 1, 1)
    assert np.allclose(belief.mean, [3 / 7, 2 / 7, 2 / 7])
    model = belief.model()
    assert (model.i1, model.i2) == pytest.approx((3 / 7, 2 / 7))
    assert belief.model(0.01) == HumanModel(0.43, 0.29)
    assert np.all(belief.std > 0) and np.all(belief.observe("g" * 100).std[1:] < belief.std[1:])


def test_prior_from_a_guess():
    belief = DirichletHuman.from_prior_mean(HumanModel(0.6, 0.3), 10)
    assert belief.alpha == pytest.approx((6, 3, 1))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=3), st.sampled_from([0.01, 0.05, 0.1, 0.5]))
def test_rounded_estimates_are_always_valid_models(raw, resolution):
    p = np.array(raw) + 1e-12
    p = p / p.sum()
    key = rounded_key(p[None, :], resolution)[0]
    model = model_of_key(key, resolution)  # raises if I1 + I2 not in (0, 1]
    assert abs(model.i1 - p[0]) <= resolution + 1e-9 and abs(model.i2 - p[1]) <= resolution + 1e-9


def test_bad_beliefs_raise_our_errors():
    with pytest.raises(InvalidProbabilityError, match="alpha_b"):
        DirichletHuman((1, 1, 0))
    with pytest.raises(InvalidProbabilityError, match="three"):
        DirichletHuman((1, 1))
    with pytest.raises(UnknownActionError, match="'x'"):
        DirichletHuman().update("x")
    with pytest.raises(InvalidProbabilityError, match="resolution"):
        rounded_key(np.zeros((1, 3)), 0.3)
    with pytest.raises(UnknownNameError, match="planner"):
        AdaptiveRobot(3, D15, "C9")
    with pytest.raises(InvalidGameError, match="counts"):
        AdaptiveRobot(3, D15, prior=DirichletHuman().update("g"))
    with pytest.raises(InvalidGameError, match="ended"):
        play_adaptive_game(AdaptiveRobot(3, D15), ["w"])


@pytest.mark.parametrize("planner", ["C3", "optimal"])
def test_vectorized_games_equal_the_reference_loop_game_by_game(planner):
    model = HumanModel(0.4, 0.3)
    robot = AdaptiveRobot(4, D15, planner)
    result = simulate_adaptive(robot, model, games=200, seed=11)
    stream = HumanStream(model, 200, np.random.Generator(np.random.PCG64(11)))
    stream.column(int(result.adaptive.actions.max()) + 1)
    for g in range(200):
        actions = [HUMAN_ACTIONS[k] for k in stream.columns[g]]
        game = play_adaptive_game(robot, actions)
        assert game.time == pytest.approx(result.adaptive.time[g])
        assert game.errors == result.adaptive.errors[g]
        assert len(game.human_actions) == result.adaptive.actions[g]


def test_the_known_model_robot_in_the_same_engine_matches_the_exact_evaluator():
    model = HumanModel(0.5, 0.2)
    result = simulate_adaptive(AdaptiveRobot(5, D15, "optimal"), model, games=4000, seed=5)
    mean, std = exact_time(5, D15, model, solve(5, D15, model).policy)
    assert result.known_exact == pytest.approx(mean)
    assert result.known.mean == pytest.approx(mean, abs=4 * std / np.sqrt(4000))


@pytest.mark.parametrize("planner", ["C3", "optimal"])
def test_a_robot_told_the_human_has_no_regret(planner):
    """A prior worth a million actions at the true human: the adaptive robot is the known one."""
    model = HumanModel(0.6, 0.3)
    prior = DirichletHuman.from_prior_mean(model, 1e6)
    result = simulate_adaptive(AdaptiveRobot(4, Durations.from_ratio(5), planner, prior), model, games=300, seed=2)
    assert result.regret == 0.0
    assert np.array_equal(result.adaptive.time, result.known.time)


def test_adaptive_c3_reacts_like_c3_of_its_estimate():
    robot = AdaptiveRobot(3, Durations.from_ratio(5), "C3")
    belief = DirichletHuman().observe("g" * 20)
    estimate = belief.model(0.01)
    expected = case_policy("C3", 3, Durations.from_ratio(5), estimate).reactions
    from hrcopt.tasks.assembly import Board

    assert robot.react(belief, Board(3), "g") == expected["g"]
    believes_errors = DirichletHuman().observe("b" * 20 + "g")
    assert robot.react(believes_errors, Board(3), "g") == "g"  # C1 for an error-prone human


@pytest.mark.parametrize("planner", ["C3", "optimal"])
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

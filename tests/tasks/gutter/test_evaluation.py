"""Measured behaviour on the gutter task (Sec. 3): episodes through the core turn loop, the
learned robot's behaviour under the two metric sets, and the ``hrcopt gutter train`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrcopt.core.task import by_agent, play_task
from hrcopt.errors import InvalidGameError
from hrcopt.metrics import posture, time_to_completion
from hrcopt.strategies import Dominance
from hrcopt.tasks.gutter import TIME_AND_POSTURE, TIME_ONLY, Grip, evaluate, parse_angle, simulate_episode
from tests.conftest import run_cli

from .conftest import STARTS, TASK, pd_robot


def test_an_episode_is_what_its_record_says():
    """The trajectory agrees with the core record of the moves: the angle the human held is
    the grip's tilt of the two recorded angles, the time is the catalogue's time to completion."""
    run = simulate_episode(TASK, TIME_AND_POSTURE, pd_robot, -0.3, np.random.default_rng(9))
    k = run.steps_to_centre
    assert k is not None and k == len(run.record.iterations) == run.reward.size > 3
    assert run.time[-1] == pytest.approx(time_to_completion(run.record)) == pytest.approx(k * TASK.physics.step)
    for i, iteration in enumerate(run.record.iterations):
        human, robot = (parse_angle(a) for a in iteration.actions)
        assert run.human_angle[i] == human and run.robot_angle[i] == robot
        assert run.human_posture[i] == pytest.approx(float(Grip(0.25).tilt(np.array(human), np.array(robot))), abs=1e-12)
    assert run.episode_return == pytest.approx(run.reward.sum())
    assert run.ball_position[0] == -0.3 and abs(run.ball_position[-1]) <= TASK.centre_tolerance
    assert abs(run.ball_velocity[-1]) <= TASK.still_speed


def test_the_catalogues_posture_metric_measures_the_angle_the_human_held():
    """The human's moves carry the angle its hand held (the tilt): a robot holding +30 degrees
    makes it uncomfortable, and the catalogue's posture metric says how much."""
    run = simulate_episode(TASK, TIME_ONLY, lambda turn: "+30deg", -0.2, np.random.default_rng(3), max_steps=5)
    assert np.all(run.human_posture > 20.0)
    assert posture(run.record) == pytest.approx(np.mean([min(1.0, (a - 20.0) / 10.0) for a in run.human_posture]))
    assert posture(run.record) > 0.2


def test_an_episode_is_the_core_play_task():
    """simulate_episode from the task's initial state and play_task of the core give the
    same moves (the human's tremor from the task's seed)."""
    played = play_task(TASK, by_agent({"human": TASK.human.choose, "robot": pd_robot}), max_iterations=200)
    run = simulate_episode(TASK, TIME_ONLY, pd_robot, TASK.start_position, np.random.default_rng(TASK.seed))
    assert [it.actions for it in run.record.iterations] == [it.actions for it in played.record.iterations]
    assert run.ball_position[-1] == played.state.ball_position


def test_episodes_end_centred_or_at_the_horizon():
    centred = simulate_episode(TASK, TIME_ONLY, pd_robot, 0.0, np.random.default_rng(0))
    assert centred.steps_to_centre == 0 and centred.reward.size == 0 and centred.record.iterations == ()
    tilted = simulate_episode(TASK, TIME_ONLY, lambda turn: "+30deg", -0.2, np.random.default_rng(0), max_steps=3)
    assert tilted.steps_to_centre is None and tilted.reward.size == 3 and tilted.ball_position.size == 4
    with pytest.raises(InvalidGameError, match="max_steps must be an integer >= 0, got -1"):
        simulate_episode(TASK, TIME_ONLY, pd_robot, 0.2, np.random.default_rng(0), max_steps=-1)


def test_learned_policy_centres_the_ball(trained):
    for name, (_, behaviour) in trained.items():
        assert behaviour.completed == 1.0, name
        assert behaviour.final_distance <= TASK.centre_tolerance
        assert behaviour.steps_to_centre <= 15  # 1.5 s from up to 0.4 m off-centre
        for run in behaviour.episodes:
            assert abs(run.ball_position[-1]) <= TASK.centre_tolerance
            assert abs(run.ball_velocity[-1]) <= TASK.still_speed


def test_learned_policy_respects_the_angle_constraint(trained):
    for _, behaviour in trained.values():
        angles = np.concatenate([r.robot_angle for r in behaviour.episodes])
        assert np.all(np.abs(angles) <= 30.0)  # +-40 are available but penalised, so never chosen


def test_time_plus_posture_keeps_the_human_in_comfort_more_often(trained):
    """Measured (seeded): time only puts the human outside [-20, 20] about 2/3 of the steps,
    time + posture under 1 %; the margin asserted is wide."""
    time_only = trained["time"][1]
    with_posture = trained["time+posture"][1]
    assert time_only.out_of_comfort > 0.4
    assert with_posture.out_of_comfort < 0.05
    assert time_only.out_of_comfort - with_posture.out_of_comfort > 0.35
    # the price: time only is at least as fast
    assert time_only.steps_to_centre <= with_posture.steps_to_centre


def test_behaviour_is_measured_from_its_episodes(trained):
    behaviour = trained["time+posture"][1]
    postures = np.concatenate([r.human_posture for r in behaviour.episodes])
    assert behaviour.out_of_comfort == np.mean(np.abs(postures) > 20.0)
    assert behaviour.max_human_angle == np.max(np.abs(postures))
    assert behaviour.median_human_angle == np.median(np.abs(postures))
    assert behaviour.p90_human_angle == np.percentile(np.abs(postures), 90)
    commanded = np.concatenate([r.robot_angle for r in behaviour.episodes])
    assert sum(behaviour.robot_angle_steps.values()) == commanded.size == postures.size
    assert behaviour.robot_angle_steps["+20deg"] == np.sum(commanded == 20.0)
    assert behaviour.mean_return == pytest.approx(np.mean([r.episode_return for r in behaviour.episodes]))
    assert len(behaviour.episodes) == STARTS.size
    assert set(behaviour.summary()) == {"metrics", "method", "final_distance_m", "steps_to_centre", "completed",
                                        "out_of_comfort", "max_human_angle_deg", "median_human_angle_deg",
                                        "p90_human_angle_deg", "robot_angle_steps", "mean_return"}


def test_the_dominance_strategy_behaves_as_the_greedy_robot(trained):
    policy = trained["time"][0].policy
    greedy = evaluate(policy, STARTS[:8], np.random.default_rng(2))
    by_strategy = evaluate(policy, STARTS[:8], np.random.default_rng(2), strategy=Dominance())
    assert [r.record for r in greedy.episodes] == [r.record for r in by_strategy.episodes]


def test_evaluation_needs_a_start(trained):
    with pytest.raises(InvalidGameError, match="at least one start state"):
        evaluate(trained["time"][0].policy, [], np.random.default_rng(0))


def test_cli_gutter_train_writes_figures_and_measured_numbers(tmp_path):
    result = run_cli("gutter", "train", "--method", "q-learning", "--episodes", "20", "--metrics", "time+posture",
                     "--seed", "1", "--out", str(tmp_path), "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["method"] == "q-learning" and doc["metrics"] == "time+posture" and doc["episodes"] == 20
    assert set(doc["summary"]) == {"time", "time+posture"}
    for s in doc["summary"].values():
        assert 0.0 <= s["out_of_comfort"] <= 1.0 and s["final_distance_m"] >= 0.0
    assert doc["learning_curve"]["points"] == 20
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["gutter_behaviour_q-learning.png", "gutter_behaviour_q-learning.svg",
                            "gutter_learning_curve_q-learning_time-posture.png",
                            "gutter_learning_curve_q-learning_time-posture.svg"])
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)


@pytest.mark.parametrize("args, words", [
    (("--method", "sarsa"), "unknown method 'sarsa'"),
    (("--metrics", "speed"), "unknown gutter metric set 'speed'"),
    (("--episodes", "0"), "--episodes must be a positive integer"),
])
def test_cli_bad_parameters_print_one_line_and_exit_2(tmp_path, args, words):
    result = run_cli("gutter", "train", *args, "--out", str(tmp_path))
    assert result.returncode == 2
    assert words in result.stderr and len(result.stderr.strip().splitlines()) == 1

"""The gutter task under the core task protocol (Sec. 3): its states, the iteration played in
each (simultaneous moves, the human's one drawn angle, the robot's angles), and episodes
played by the core turn loop equal to the physics integrated by hand."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrcopt.core import State, Task
from hrcopt.core.task import Turn, by_agent, play_iteration, play_task
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.humans import HumanBehaviour
from hrcopt.metrics import time_to_completion
from hrcopt.tasks.gutter import (
    TIME_AND_POSTURE,
    Grip,
    GutterGrid,
    GutterHuman,
    GutterPhysics,
    GutterState,
    GutterTask,
    HumanTremor,
    angle_name,
    parse_angle,
    play_step,
    robot_plays,
    robot_reward,
)

from .conftest import TASK, assert_refused_naming, pd_robot

PLAYERS = by_agent({"human": TASK.human.choose, "robot": pd_robot})


def test_the_task_and_its_states_implement_the_core_protocols():
    assert isinstance(TASK, Task) and TASK.name == "gutter" and TASK.order == "simultaneous"
    assert [(a.name, a.kind) for a in TASK.agents] == [("human", "human"), ("robot", "robot")]
    assert set(TASK.metric_sets) == {"time", "time+posture"}
    assert isinstance(TASK.behaviour["human"], HumanBehaviour)
    state = TASK.initial_state()
    assert isinstance(state, State) and state.task is TASK
    assert (state.ball_position, state.ball_velocity, state.step) == (TASK.start_position, 0.0, 0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.ball_position = 0.0  # type: ignore[misc]
    assert hash(state) == hash(dataclasses.replace(state)) and state == dataclasses.replace(state)


def test_the_iteration_of_a_state_offers_the_human_the_angle_it_draws():
    """The human's one action is clip(clip(-30 C_b) + 4 z_0), z_0 the first standard-normal
    draw of the task's seed (drawn here independently)."""
    state = TASK.initial_state()
    z0 = np.random.default_rng(TASK.seed).standard_normal()
    expected = float(np.clip(np.clip(30.0 * 0.4, -45, 45) + 4.0 * z0, -45, 45))
    it = state.iteration()
    assert it.state is state and it.order == "simultaneous" and it.iteration_time == TASK.physics.step
    assert state.legal_actions(0) == (angle_name(expected),) == it.agents[0].action_names
    assert state.human_angle == expected
    assert state.legal_actions(1) == it.agents[1].action_names == tuple(angle_name(a) for a in range(-40, 41, 10))
    assert state.iteration() is it  # one state, one iteration (the draw is kept)
    assert TASK.human.action_probabilities(state, it.agents[0]) == {angle_name(expected): 1.0}


def test_the_tremor_is_drawn_lazily_in_order_and_kept():
    rng = np.random.default_rng(4)
    tremor = HumanTremor(rng)
    assert tremor.drawn == ()
    z2 = tremor[2]
    assert tremor.drawn == tuple(np.random.default_rng(4).standard_normal(3)) and tremor[2] == z2
    fixed = HumanTremor(draws=(0.5,))
    assert fixed[0] == 0.5
    with pytest.raises(InvalidGameError, match="holds 1 draw.*needs draw z_1"):
        fixed[1]


def test_both_agents_act_at_once_through_the_turn_loop():
    state = TASK.state(0.2, 0.0, np.random.default_rng(0))
    turn = Turn.begin(state)
    assert turn.agent_name == "human" and turn.given == {}
    turn = turn.play(state.human_action)
    assert turn.agent_name == "robot" and turn.given == {} and turn.state is state  # not moved yet
    turn = turn.play("+10deg")
    assert turn.over and turn.state.step == 1
    x, v = GutterPhysics().advance(0.2, 0.0, Grip().tilt(state.human_angle, 10.0))
    assert (turn.state.ball_position, turn.state.ball_velocity) == (x, v)
    record = turn.record()
    assert record.order == "simultaneous" and record.actions == (state.human_action, "+10deg")
    assert [m.progress for m in record.moves] == [1.0 if abs(state.human_angle) <= 30 else -1.0, 1.0]
    assert record.time == TASK.physics.step


def test_illegal_moves_are_refused():
    state = TASK.state(0.2, 0.0, np.random.default_rng(0))
    with pytest.raises(UnknownActionError, match="cannot play '\\+5deg' now; legal actions: -40deg"):
        Turn.begin(state).play(state.human_action).play("+5deg")
    with pytest.raises(UnknownActionError, match="the human's only action in this state is"):
        state.apply(0, "+1deg")
    with pytest.raises(InvalidGameError, match="apply the human's angle \\(agent 0\\) before the robot's"):
        state.apply(1, "+10deg")
    with pytest.raises(UnknownActionError, match="unknown action '\\+5deg' for robot"):
        state.apply(0, state.human_action).apply(1, "+5deg")
    with pytest.raises(InvalidGameError, match="already set its angle"):
        state.apply(0, state.human_action).apply(0, state.human_action)
    with pytest.raises(InvalidGameError, match="agents 0 \\(human\\) and 1 \\(robot\\), got agent 2"):
        state.legal_actions(2)
    centred = TASK.state(0.0, 0.0, np.random.default_rng(0))
    assert centred.complete
    with pytest.raises(InvalidGameError, match="complete"):
        centred.iteration()


def test_play_task_plays_an_episode_equal_to_the_physics_by_hand():
    """The core's play_task runs the gutter to completion; replaying its moves by hand (the
    human's draws from the same seed, vector physics, the grip) gives the same ball."""
    played = play_task(TASK, PLAYERS, max_iterations=200)
    assert played.state.complete and played.state.step == len(played.record.iterations) > 3
    assert played.time == pytest.approx(len(played.record.iterations) * TASK.physics.step)
    assert time_to_completion(played.record) == pytest.approx(played.time)
    z = np.random.default_rng(TASK.seed).standard_normal(len(played.record.iterations))
    x, v = np.array([TASK.start_position]), np.array([0.0])
    for k, iteration in enumerate(played.record.iterations):
        human, robot = (parse_angle(a) for a in iteration.actions)
        assert human == pytest.approx(np.clip(np.clip(-30.0 * x[0], -45, 45) + 4.0 * z[k], -45, 45), abs=1e-12)
        assert [m.agent for m in iteration.moves] == ["human", "robot"]
        x, v = GutterPhysics().advance(x, v, 0.25 * human + 0.75 * robot)
    assert played.state.ball_position == pytest.approx(x[0], abs=1e-9)
    assert played.state.ball_velocity == pytest.approx(v[0], abs=1e-9)
    assert abs(x[0]) <= TASK.centre_tolerance and abs(v[0]) <= TASK.still_speed


def test_a_step_is_rewarded_for_the_profile_played():
    state = TASK.state(-0.25, 0.3, np.random.default_rng(2))
    step = play_step(state, robot_plays("+20deg"), TIME_AND_POSTURE)
    assert step.start is state and step.record.actions == (state.human_action, "+20deg")
    assert step.reward == robot_reward(TIME_AND_POSTURE, TASK.constraint, state.iteration(), step.profile)
    assert (step.outcome.ball_position, step.outcome.ball_velocity) == (step.state.ball_position, step.state.ball_velocity)
    assert step.outcome.human_posture == Grip().tilt(state.human_angle, 20.0)
    assert step.robot_angle == 20.0 and step.human_angle == state.human_angle
    after, record = play_iteration(state, by_agent({"human": TASK.human.choose, "robot": robot_plays("+20deg")}))
    assert after == step.state and record.actions == step.record.actions
    human_move, robot_move = step.record.moves
    assert human_move.value == step.outcome.human_posture and robot_move.value is None
    assert [dataclasses.replace(m, value=None) for m in step.record.moves] == list(record.moves)


def test_human_tremor_quadrature_has_the_right_moments():
    offsets, weights = GutterHuman(noise=4.0).quadrature()
    assert weights.sum() == pytest.approx(1.0)
    assert np.dot(weights, offsets) == pytest.approx(0.0, abs=1e-12)
    assert np.dot(weights, offsets**2) == pytest.approx(16.0)
    assert np.dot(weights, offsets**4) == pytest.approx(3 * 4.0**4)  # Gaussian kurtosis
    assert GutterHuman(noise=0.0).quadrature()[0].tolist() == [0.0]


def test_the_human_aims_back_at_the_centre_within_reach():
    human = GutterHuman(centring_gain=30.0, noise=4.0, reach=45.0)
    assert human.angle(0.2, 0.0) == pytest.approx(-6.0) and human.angle(-0.2, 1.0) == pytest.approx(10.0)
    assert human.angle(-2.0, 3.0) == 45.0  # aim clipped to the reach, then the tremor clipped again
    assert np.allclose(human.mean_angle([0.2, -2.0]), [-6.0, 45.0])


def test_grid_weights_reproduce_linear_functions_and_nearest_states():
    grid = GutterGrid()
    xs, vs = grid.states()
    rng = np.random.default_rng(1)
    x, v = rng.uniform(-0.5, 0.5, 50), rng.uniform(-1.5, 1.5, 50)
    idx, w = grid.weights(x, v)
    assert np.allclose(w.sum(axis=1), 1.0)
    assert np.allclose((xs[idx] * w).sum(axis=1), x) and np.allclose((vs[idx] * w).sum(axis=1), v)
    nearest = grid.nearest(x, v)
    assert [grid.nearest(a, b) for a, b in zip(x, v)] == nearest.tolist()
    assert np.all(np.abs(xs[nearest] - x) <= (grid.x[1] - grid.x[0]) / 2 + 1e-12)


@pytest.mark.parametrize(
    "make, bad, words",
    [
        (lambda: GutterHuman(noise=-1.0), -1.0, "human tremor \\(degrees\\) must be in \\[0, inf\\]"),
        (lambda: GutterHuman(reach=0.0), 0.0, "human reach"),
        (lambda: GutterTask(robot_angles=(10.0, 95.0)), 95.0, "robot angle \\(degrees\\) must be in \\[-90, 90\\]"),
        (lambda: GutterTask(centre_tolerance=0.0), 0.0, "centre tolerance"),
        (lambda: GutterTask(start_position=0.8), 0.8, "start position \\(m\\) must be in \\[-0.5, 0.5\\]"),
        (lambda: GutterTask(seed=-1), -1, "seed must be an integer >= 0"),
        (lambda: GutterTask(start_position=0.02), 0.02, "start position must be more than the centre tolerance 0.05 m"),
        (lambda: GutterGrid(positions=2), 2, "number of grid positions must be an integer >= 3"),
        (lambda: TASK.state(0.7, 0.0, np.random.default_rng(0)), 0.7, "ball position \\(m\\) must be in \\[-0.5, 0.5\\]"),
        (lambda: TASK.state(0.0, float("inf"), np.random.default_rng(0)), float("inf"), "ball velocity"),
        (lambda: HumanTremor(draws=(float("nan"),)), float("nan"), "a tremor draw"),
    ],
)
def test_bad_task_parameters_raise_our_error_naming_the_value(make, bad, words):
    assert_refused_naming(make, bad, words)


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: GutterTask(robot_angles=()), "at least one angle; got an empty robot_angles"),
        (lambda: GutterTask(robot_angles=(10.0, 10.0)), "robot angles must be distinct, got \\(10.0, 10.0\\)"),
        (lambda: TASK.state(0.1), "needs the human's tremor"),
        (lambda: TASK.state(0.1, 0.0, 42), "tremor must be a numpy.random.Generator .* got int"),
        (lambda: HumanTremor(), "needs a numpy Generator \\(rng\\) or at least one draw"),
        (lambda: GutterState(TASK, 0.0, 0.0, "tremor"), "needs a GutterTask and a HumanTremor"),
    ],
)
def test_bad_task_inputs_say_what_was_expected(make, words):
    with pytest.raises(InvalidGameError, match=words):
        make()

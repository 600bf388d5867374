"""Learning on the gutter task (Eq. 8): the transition model keeps the physics, value
iteration is Bellman-optimal, the MDP's rewards are the episodes' rewards (one metric
protocol), changing the metric set is the only change, Q-learning on the Gymnasium
environment gets close to value iteration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hrcopt.core import MetricSet, WeightedReward
from hrcopt.errors import InvalidGameError, UnknownActionError, UnknownNameError
from hrcopt.methods.bellman import policy_evaluation, q_values
from hrcopt.strategies import Dominance
from hrcopt.tasks.decisions import decide
from hrcopt.tasks.gutter import (
    TIME_AND_POSTURE,
    TIME_ONLY,
    BallCentring,
    GutterEnv,
    HumanComfort,
    GutterTask,
    HumanTremor,
    evaluate,
    gutter_mdp,
    outcome_key,
    parse_angle,
    play_step,
    robot_plays,
    robot_reward,
    simulate_episode,
    train,
    train_q_learning,
    train_value_iteration,
)
from hrcopt.tasks.gutter.learning import GUTTER_DECISION, LearnedValues

from .conftest import STARTS, TASK, pd_action, pd_robot


def test_transition_model_keeps_the_mean_of_the_physics(trained):
    """Bilinear spreading reproduces linear functions: under P[a, s, :] the expected next
    position and velocity equal the physics' own, averaged over the human's tremor."""
    mdp = trained["time"][0].mdp
    grid = TASK.grid()
    xs, vs = grid.states()
    offsets, w = TASK.human.quadrature()
    rng = np.random.default_rng(0)
    for s in rng.choice(np.flatnonzero(~mdp.terminal), 60, replace=False):
        for a, angle in enumerate(TASK.robot_angles):
            human = np.clip(TASK.human.mean_angle(xs[s]) + offsets, -45, 45)
            x2, v2, _ = TASK.advance(np.full(w.size, xs[s]), np.full(w.size, vs[s]), human, angle)
            if np.any(np.abs(v2) > grid.max_speed):
                continue  # clipped to the grid: the mean is not kept there
            assert mdp.transitions[a, s] @ xs == pytest.approx(np.dot(w, x2), abs=1e-9)
            assert mdp.transitions[a, s] @ vs == pytest.approx(np.dot(w, v2), abs=1e-9)


def test_mdp_rewards_are_the_episode_rewards_averaged_over_the_tremor(trained):
    """R[a, s] of the MDP equals the quadrature mean of the reward an episode's step gets
    (play_step through the turn loop) from the grid state with the human at each node."""
    mdp = trained["time+posture"][0].mdp
    xs, vs = TASK.grid().states()
    nodes, w = np.polynomial.hermite_e.hermegauss(TASK.human.QUADRATURE)
    w = w / w.sum()
    rng = np.random.default_rng(8)
    for s in rng.choice(np.flatnonzero(~mdp.terminal), 25, replace=False):
        for a in rng.choice(len(TASK.robot_angles), 3, replace=False):
            rewards = [play_step(TASK.state(xs[s], vs[s], HumanTremor(draws=(z,))), robot_plays(TASK.robot_actions[a]),
                                 TIME_AND_POSTURE).reward for z in nodes]
            assert mdp.rewards[a, s] == pytest.approx(np.dot(w, rewards), abs=1e-9)
    assert np.all(mdp.rewards[:, mdp.terminal] == 0.0)


def test_value_iteration_satisfies_bellman_optimality(trained):
    for training, _ in trained.values():
        mdp, v = training.mdp, training.values
        q = q_values(mdp, v)
        live = ~mdp.terminal
        # V(s) = max_a (R(s, a) + gamma sum P V(s')) on every non-terminal state (Eq. 8)
        assert np.max(np.abs(q.max(axis=0)[live] - v[live])) < 1e-8
        # the greedy policy (the dominance strategy's choice) achieves V exactly
        policy = np.argmax(q, axis=0)
        assert np.max(np.abs(policy_evaluation(mdp, policy) - v)) < 1e-6
        assert np.allclose(mdp.transitions.sum(axis=2), 1.0)


def test_value_iteration_curve_improves_and_converges(trained):
    for training, _ in trained.values():
        c = training.curve
        assert c.residual[-1] < c.residual[0] * 1e-3
        assert np.isfinite(c.returns[-1]) and c.returns[-1] >= np.nanmax(c.returns) - 1e-9


def test_dominance_picks_the_max_of_eq_8(trained):
    policy = trained["time"][0].policy
    rng = np.random.default_rng(3)
    for x, v in zip(rng.uniform(-0.5, 0.5, 40), rng.uniform(-1.5, 1.5, 40)):
        values = policy.action_values(x, v)
        assert policy.decide(x, v, Dominance()) == TASK.robot_angles[int(np.argmax(values))]
        assert parse_angle(policy.decide_action(x, v)) == TASK.robot_angles[policy.greedy_index(x, v)]


@pytest.mark.slow
def test_the_tasks_decision_is_dominance_on_the_learned_values(trained):
    """d_{M,S} of the task on one iteration (GUTTER_DECISION, what POST /v1/decide answers):
    the angle the policy value iteration learned picks by dominance at the state's observation
    (C_b, velocity), its values Q(s, a) of Eq. 8 the utilities. The robot does not see the
    human's draw, keeps within the constraint [-30, 30] degrees (Sec. 3) and tilts a mirrored
    ball by the mirrored angle (the physics is symmetric about C_g)."""
    assert TASK.decision is GUTTER_DECISION
    for metrics in (TIME_ONLY, TIME_AND_POSTURE):
        policy = trained[metrics.name][0].policy
        for x, v in [(-0.4, 0.0), (0.25, -0.3), (0.1, 0.5), (-0.33, 0.17)]:
            seen = set()
            for z in (-1.0, 0.0, 1.5):
                d = decide(TASK, metrics, {}, state=TASK.state(x, v, HumanTremor(draws=(z,))))
                assert (d.agent, d.action) == ("robot", policy.decide_action(x, v))
                assert list(d.utilities.values()) == pytest.approx(policy.action_values(x, v))
                seen.add(d.action)
            assert len(seen) == 1 and abs(parse_angle(d.action)) <= 30
            mirrored = decide(TASK, metrics, {}, state=TASK.state(-x, -v, HumanTremor(draws=(0.0,))))
            assert parse_angle(mirrored.action) == -parse_angle(d.action)


def test_the_learned_values_model_a_gutter_state_only():
    iteration = TASK.iteration_at(-0.4, 0.0, 5.0)  # a stand-alone iteration: no state to read the values at
    with pytest.raises(InvalidGameError, match="the gutter's learned values are those of a gutter state"):
        LearnedValues().build(iteration, TIME_ONLY, None)


def test_changing_the_metric_set_is_the_only_change(trained):
    t, tp = trained["time"][0], trained["time+posture"][0]
    # same task, same physics: identical transitions; rewards differ by the posture term only
    assert np.array_equal(t.mdp.transitions, tp.mdp.transitions)
    posture_only = MetricSet("posture", (WeightedReward(("posture",), HumanComfort(), 1.0),))
    only_g = gutter_mdp(TASK, MetricSet("only G", (WeightedReward(("none",), BallCentring(gain=0.0), 1.0),)))
    p = gutter_mdp(TASK, posture_only)
    assert np.allclose(tp.mdp.rewards - t.mdp.rewards, p.rewards - only_g.rewards)
    # and the learned behaviour differs
    assert np.any(t.policy.q.argmax(axis=0)[~t.mdp.terminal] != tp.policy.q.argmax(axis=0)[~tp.mdp.terminal])


@dataclass(frozen=True)
class RobotEffort:
    """A user's own metric, unknown to the task, written against the core protocol only:
    robot effort, -gain per degree of the robot's commanded angle (read from the profile)."""

    gain: float = 0.1

    def reward(self, profile, agent, progress, iteration) -> float:
        return -self.gain * abs(parse_angle(profile["robot"]))


def test_a_new_metric_is_one_object_passed_in(trained):
    effort = MetricSet("time+effort", (WeightedReward(("time_to_completion",), BallCentring(), 1.0),
                                       WeightedReward(("robot effort",), RobotEffort(), 1.0)))
    base = trained["time"][1]
    frugal = evaluate(train(TASK, effort, curve_sweeps=0).policy, STARTS, np.random.default_rng(11))
    assert frugal.metrics == "time+effort"

    def mean_angle(b):
        return np.mean(np.concatenate([np.abs(r.robot_angle) for r in b.episodes]))

    assert mean_angle(frugal) < mean_angle(base)
    assert frugal.completed == 1.0


@dataclass(frozen=True)
class NearTheRobotsStop:
    """A broken rule: no number once the ball comes near the robot's stop."""

    def reward(self, profile, agent, progress, iteration) -> float:
        return float("nan") if iteration.quantity(outcome_key("next_ball_position", profile.actions)) > 0.45 else 0.0


def test_a_metric_giving_non_finite_rewards_is_refused():
    broken = MetricSet("broken", (WeightedReward(("time_to_completion",), NearTheRobotsStop()),))
    TASK.check_metrics(broken)  # fine in the initial state, the ball at -0.4 m
    with pytest.raises(InvalidGameError, match="metric set 'broken' gives a non-finite reward nan to robot angle "
                                               "-40deg at C_b = 0.5 m"):
        gutter_mdp(TASK, broken, TASK.grid(5, 5))
    with pytest.raises(InvalidGameError, match="reward of .* is nan; expected a finite number"):
        GutterEnv(GutterTask(start_position=0.48), broken)


# --------------------------------------------------------------------------- the Gymnasium env


@pytest.mark.filterwarnings("ignore:.*Box observation space m.*infinity:UserWarning")  # the ball's speed is not bounded
def test_the_environment_passes_gymnasiums_checker():
    env = GutterEnv(TASK, TIME_AND_POSTURE)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and info == {"step": 0}
    again, _ = env.reset(seed=3)
    assert np.array_equal(obs, again)


def test_an_env_episode_is_the_simulated_episode():
    """Same start, same generator, same robot: the env's steps (obs, reward, terminated)
    are the steps of simulate_episode."""
    env = GutterEnv(TASK, TIME_AND_POSTURE)
    env.np_random = np.random.default_rng(5)
    obs, _ = env.reset(options={"position": 0.3})
    episode = simulate_episode(TASK, TIME_AND_POSTURE, pd_robot, 0.3, np.random.default_rng(5))
    index = {name: i for i, name in enumerate(TASK.robot_actions)}
    rewards, positions, terminated = [], [obs[0]], False
    while not terminated:
        action = index[pd_action(env.state)]
        obs, reward, terminated, truncated, info = env.step(action)
        assert not truncated and info["robot_angle"] == TASK.robot_angles[action]
        rewards.append(reward)
        positions.append(obs[0])
    assert rewards == episode.reward.tolist()
    assert positions == episode.ball_position.tolist()
    with pytest.raises(InvalidGameError, match="the episode is over"):
        env.step(0)


def test_the_environment_truncates_at_its_horizon_and_refuses_bad_actions():
    env = GutterEnv(TASK, "time", max_steps=2, starts=[0.4])
    obs, _ = env.reset(seed=0)
    assert obs.tolist() == [0.4, 0.0]
    _, _, terminated, truncated, _ = env.step(8)  # +40 degrees: the ball runs away
    assert (terminated, truncated) == (False, False)
    _, _, terminated, truncated, _ = env.step(8)
    assert (terminated, truncated) == (False, True)
    env.reset(seed=0)
    for bad in (9, -1, 2.0, "+20deg"):
        with pytest.raises(UnknownActionError, match="index of an angle in 0..8"):
            env.step(bad)
    with pytest.raises(InvalidGameError, match="unknown reset option 'speed'"):
        env.reset(options={"speed": 1.0})
    with pytest.raises(InvalidGameError, match="call reset\\(\\) before step\\(\\)"):
        GutterEnv(TASK).step(0)
    with pytest.raises(InvalidGameError, match="has no reward rule"):
        GutterEnv(TASK, MetricSet("nothing"))


def test_the_env_reward_is_the_robot_reward_of_the_step():
    env = GutterEnv(TASK, TIME_AND_POSTURE)
    env.reset(seed=1)
    state = env.state
    _, reward, _, _, info = env.step(2)
    profile = state.iteration().profile((state.human_action, TASK.robot_actions[2]))
    assert reward == robot_reward(TIME_AND_POSTURE, TASK.constraint, state.iteration(), profile)
    assert info["human_angle"] == state.human_angle


@pytest.mark.slow
def test_q_learning_gets_close_to_value_iteration():
    """Q-learning by trial and error on the continuous simulation (coarser grid, to stay fast)
    against value iteration on the same grid, evaluated on the same starts and human draws."""
    grid = TASK.grid(21, 15)
    vi = train_value_iteration(TASK, TIME_ONLY, grid=grid)
    ql = train_q_learning(TASK, TIME_ONLY, episodes=1000, rng=np.random.default_rng(0), grid=grid)
    v = evaluate(vi.policy, STARTS, np.random.default_rng(5))
    q = evaluate(ql.policy, STARTS, np.random.default_rng(5))
    assert q.completed == 1.0
    assert q.mean_return >= v.mean_return - 0.35 * abs(v.mean_return)
    assert np.all(np.abs(np.concatenate([r.robot_angle for r in q.episodes])) <= 30.0)
    assert ql.curve.returns[-100:].mean() > ql.curve.returns[:100].mean()


def test_q_learning_is_reproducible_from_its_generator():
    grid = TASK.grid(11, 7)
    a = train_q_learning(TASK, TIME_ONLY, episodes=30, rng=np.random.default_rng(7), grid=grid, max_steps=40)
    b = train_q_learning(TASK, TIME_ONLY, episodes=30, rng=np.random.default_rng(7), grid=grid, max_steps=40)
    assert np.array_equal(a.policy.q, b.policy.q) and np.array_equal(a.curve.returns, b.curve.returns)
    assert a.curve.unit == "episode" and a.curve.returns.size == 30 and np.all(a.curve.steps <= 40)


@pytest.mark.parametrize(
    "make, error, words",
    [
        (lambda: train(TASK, "speed"), UnknownNameError, "unknown gutter metric set 'speed'; expected one of time, time\\+posture"),
        (lambda: train(TASK, "time", "sarsa"), UnknownNameError, "unknown gutter method 'sarsa'; expected one of value-iteration, q-learning"),
        (lambda: train(TASK, "time", "q-learning"), InvalidGameError, "pass rng=numpy.random.default_rng\\(seed\\)"),
        (lambda: train(TASK, "time", "q-learning", episodes=0, rng=np.random.default_rng(0)), InvalidGameError,
         "episodes must be an integer >= 1, got 0"),
        (lambda: train_q_learning(TASK, TIME_ONLY, episodes=1, rng=0), InvalidGameError, "rng must be a numpy.random.Generator"),
        (lambda: gutter_mdp(TASK, TIME_ONLY, gamma=1.5), InvalidGameError, "discount factor gamma must be in \\(0, 1\\], got 1.5"),
    ],
)
def test_bad_learning_parameters_raise_our_errors(make, error, words):
    with pytest.raises(error, match=words):
        make()

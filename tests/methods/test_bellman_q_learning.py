"""Tabular Q-learning (the sample-based Bellman equation, Eq. 8) against value iteration on
small MDPs where the optimum is known exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import HrcoptError, InvalidGameError, InvalidProbabilityError
from hrcopt.methods.bellman import TabularMDP, policy_evaluation, q_learning, q_values, value_iteration


def random_mdp(seed: int, n_states: int = 6, n_actions: int = 3, gamma: float = 0.9) -> TabularMDP:
    """A random MDP whose last state is terminal, every state able to reach it."""
    rng = np.random.default_rng(seed)
    p = rng.random((n_actions, n_states, n_states)) ** 3
    p[:, :, -1] += 0.05
    p /= p.sum(axis=2, keepdims=True)
    terminal = np.zeros(n_states, dtype=bool)
    terminal[-1] = True
    p[:, -1, :] = 0.0
    p[:, -1, -1] = 1.0
    r = -rng.random((n_actions, n_states)) * 2.0
    r[:, -1] = 0.0
    return TabularMDP(p, r, terminal, gamma)


class Sampler:
    """The MDP as a black box: Q-learning sees only samples s' ~ P[a, s, :] and R[a, s]."""

    def __init__(self, mdp: TabularMDP, start: int | None = None) -> None:
        self.mdp, self.start, self.s = mdp, start, 0
        self.taken: list[tuple[int, int]] = []

    def reset(self, rng: np.random.Generator) -> int:
        live = np.flatnonzero(~self.mdp.terminal)
        self.s = int(live[rng.integers(live.size)]) if self.start is None else self.start
        return self.s

    def step(self, a: int, rng: np.random.Generator) -> tuple[int, float, bool]:
        self.taken.append((self.s, a))
        r = float(self.mdp.rewards[a, self.s])
        self.s = int(rng.choice(self.mdp.terminal.size, p=self.mdp.transitions[a, self.s]))
        return self.s, r, bool(self.mdp.terminal[self.s])


def learn(mdp: TabularMDP, episodes: int, seed: int, **kwargs):
    env = Sampler(mdp)
    n_a, n_s = mdp.rewards.shape
    return q_learning(env.step, env.reset, n_s, n_a, episodes=episodes, rng=np.random.default_rng(seed),
                      gamma=mdp.gamma, max_steps=200, **kwargs), env


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_greedy_q_policy_is_near_optimal(seed):
    mdp = random_mdp(seed)
    optimal, _ = value_iteration(mdp)
    result, _ = learn(mdp, 1500, seed, epsilon=(1.0, 0.2), learning_rate=1.0, learning_rate_decay=0.7)
    learned = policy_evaluation(mdp, result.policy)
    live = ~mdp.terminal
    # the greedy policy of the learned Q is within 5 % of the optimum in every state
    assert np.all(learned[live] >= optimal[live] - 0.05 * np.abs(optimal[live]))
    # and Q itself approximates the fixed point Q* = R + gamma P V* (Eq. 8) on visited pairs
    q_star = q_values(mdp, optimal)
    visited = result.visits > 200
    assert np.max(np.abs(result.q[visited] - q_star[visited])) < 0.1 * np.max(np.abs(q_star[:, live]))


def test_learning_curve_has_one_point_per_episode_and_improves():
    mdp = random_mdp(3)
    result, _ = learn(mdp, 800, 3)
    assert result.returns.shape == (800,) and result.steps.shape == (800,)
    assert np.all(result.steps >= 1)
    assert result.returns[-200:].mean() > result.returns[:50].mean()


def test_same_seed_same_result_and_different_seed_differs():
    mdp = random_mdp(4)
    a, _ = learn(mdp, 200, 7)
    b, _ = learn(mdp, 200, 7)
    c, _ = learn(mdp, 200, 8)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.returns, b.returns)
    assert not np.array_equal(a.q, c.q)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_unavailable_actions_are_never_taken(seed):
    mdp = random_mdp(seed % 50, n_states=5, n_actions=3)
    available = np.ones((3, 5), dtype=bool)
    available[0, :] = False
    available[2, 1] = False
    env = Sampler(mdp)
    result = q_learning(env.step, env.reset, 5, 3, episodes=20, rng=np.random.default_rng(seed), gamma=0.9,
                        max_steps=30, available=available)
    assert all(available[a, s] for s, a in env.taken)
    assert np.all(np.isneginf(result.q[~available]))
    assert np.all(available[result.policy, np.arange(5)])


def test_bad_parameters_raise_our_errors():
    mdp = random_mdp(0)
    env = Sampler(mdp)
    ok = dict(episodes=1, rng=np.random.default_rng(0))
    with pytest.raises(InvalidGameError, match="numpy.random.Generator"):
        q_learning(env.step, env.reset, 6, 3, episodes=1, rng=0)
    with pytest.raises(InvalidGameError, match="episodes"):
        q_learning(env.step, env.reset, 6, 3, episodes=0, rng=np.random.default_rng(0))
    with pytest.raises(InvalidGameError, match="gamma"):
        q_learning(env.step, env.reset, 6, 3, gamma=0.0, **ok)
    with pytest.raises(InvalidProbabilityError, match="epsilon"):
        q_learning(env.step, env.reset, 6, 3, epsilon=1.5, **ok)
    with pytest.raises(InvalidProbabilityError, match="learning_rate"):
        q_learning(env.step, env.reset, 6, 3, learning_rate=0.0, **ok)
    with pytest.raises(InvalidGameError, match="available"):
        q_learning(env.step, env.reset, 6, 3, available=np.zeros((3, 6), dtype=bool), **ok)
    assert issubclass(InvalidGameError, HrcoptError)

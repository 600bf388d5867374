"""Policy iteration and value iteration solve the same Bellman equation (Eq. 8)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.methods.bellman import TabularMDP, policy_evaluation, policy_iteration, q_values, value_iteration


def random_mdp(rng: np.random.Generator, states: int = 6, actions: int = 3, gamma: float = 0.9) -> TabularMDP:
    p = rng.random((actions, states, states))
    p /= p.sum(axis=2, keepdims=True)
    terminal = np.zeros(states, dtype=bool)
    terminal[-1] = True
    p[:, -1, :] = 0.0
    p[:, -1, -1] = 1.0
    rewards = -rng.random((actions, states))
    rewards[:, -1] = 0.0
    return TabularMDP(p, rewards, terminal, gamma)


@pytest.mark.parametrize("seed", range(20))
def test_policy_iteration_reaches_the_value_iteration_optimum(seed):
    mdp = random_mdp(np.random.default_rng(seed))
    v_star, _ = value_iteration(mdp, tol=1e-12)
    values, policy, steps = policy_iteration(mdp, np.zeros(mdp.terminal.size, dtype=int))
    np.testing.assert_allclose(values, v_star, atol=1e-8)
    np.testing.assert_allclose(values, policy_evaluation(mdp, policy), atol=1e-12)
    # Bellman optimality (Eq. 8): V(s) = max_a Q(s, a) on the live states
    q = q_values(mdp, values)
    np.testing.assert_allclose(q.max(axis=0)[:-1], values[:-1], atol=1e-8)
    assert steps >= 0


def test_accept_can_refuse_a_step():
    mdp = random_mdp(np.random.default_rng(3))
    start = np.zeros(mdp.terminal.size, dtype=int)
    assert policy_iteration(mdp, start)[2] > 0  # the start is not optimal: there is a step to refuse
    values, policy, steps = policy_iteration(mdp, start, accept=lambda candidate: False)
    assert steps == 0 and np.array_equal(policy, start)
    np.testing.assert_allclose(values, policy_evaluation(mdp, start))

"""The compiled loops of the Bayes-adaptive robot against plain linear algebra: a fixed plan's
values are the solution of (I - T) V = c with T and c from theta restricted to each state's legal
actions and renormalised; a plan that never completes the task gives inf; their expectation over a
quadrature rule is the rule's sum."""

from __future__ import annotations

import numpy as np

from hrcopt.sim.bayes_adaptive import dirichlet_quadrature, stick_rules
from hrcopt.sim.bayes_kernels import PLAN_BLOCK, expected_plan_values, plan_values


def test_a_plans_values_solve_its_linear_system():
    rng = np.random.default_rng(4)
    K, S, M = 3, 6, 40
    P = rng.uniform(0, 1, (K, S, S + 1))
    P /= P.sum(axis=2, keepdims=True) * 1.05  # each action's transitions, a little mass lost to nowhere
    C = rng.uniform(0, 30, (K, S))
    P0, C0 = rng.uniform(0, 0.01, (S, S + 1)), rng.uniform(0, 1, S)
    mask = np.ones((S, K), dtype=bool)
    mask[S - 1, 2] = False  # the last state: the third action is not legal
    P[2, S - 1], C[2, S - 1] = 0.0, 0.0
    theta = rng.dirichlet((2.0, 3.0, 1.5), M)
    z = theta @ mask.T
    T = np.einsum("mk,kst->mst", theta, P[:, :, :S]) / z[:, :, None] + P0[None, :, :S]
    c = theta @ C / z + C0
    expected = np.linalg.solve(np.eye(S)[None] - T, c[..., None])[..., 0]
    assert np.allclose(plan_values(P, C, P0, C0, mask, theta), expected, rtol=1e-12, atol=0)


def test_a_plan_that_never_completes_is_worth_inf():
    K, S = 2, 2
    P = np.zeros((K, S, S + 1))
    P[:, 0, 0] = 1.0  # state 0 loops forever
    P[:, 1, 2] = 1.0
    C = np.ones((K, S))
    values = plan_values(P, C, np.zeros((S, S + 1)), np.zeros(S), np.ones((S, K), dtype=bool), np.array([[0.5, 0.5]]))
    assert np.isinf(values[0, 0])


def test_each_humans_values_are_its_own_across_the_blocks():
    """The humans go by blocks (PLAN_BLOCK): a human's values, bit for bit, do not depend on
    the others in the call, nor on where the blocks split them; a singular system among them
    (a human who never plays the action that completes the task) is inf alone."""
    rng = np.random.default_rng(7)
    K, S = 3, 3
    M = PLAN_BLOCK + 37
    P = rng.uniform(0, 1, (K, S, S + 1))
    P[0, :, :S] = np.eye(S)  # action 0 makes no progress: a human who only plays it never completes the task
    P[1:] /= P[1:].sum(axis=2, keepdims=True)
    C = rng.uniform(0, 30, (K, S))
    P0, C0 = np.zeros((S, S + 1)), np.zeros(S)
    mask = np.ones((S, K), dtype=bool)
    theta = rng.dirichlet((2.0, 2.0, 2.0), M)
    theta[PLAN_BLOCK - 1] = (1.0, 0.0, 0.0)  # the last of the first block
    together = plan_values(P, C, P0, C0, mask, theta)
    alone = np.concatenate([plan_values(P, C, P0, C0, mask, theta[m:m + 1]) for m in range(M)])
    assert together.tobytes() == alone.tobytes()
    assert np.isinf(together[PLAN_BLOCK - 1]).all() and np.isfinite(np.delete(together, PLAN_BLOCK - 1, axis=0)).all()


def test_a_plans_expected_values_are_the_quadratures_sum_of_its_values():
    """E[V^plan_theta] over the product rule of each row (K = 3, and K = 2: one coordinate) is
    sum_q w_q V(theta_q) over dirichlet_quadrature's points, in its order, bit for bit: the
    compiled loop makes the points, values them and sums them without storing them; a rule with a
    human who never completes the task is reported not finite."""
    rng = np.random.default_rng(11)
    for K, S, nodes in ((3, 4, 9), (2, 3, 7)):
        P = rng.uniform(0, 1, (K, S, S + 1))
        P /= P.sum(axis=2, keepdims=True) * 1.02
        C, P0, C0 = rng.uniform(0, 30, (K, S)), rng.uniform(0, 0.01, (S, S + 1)), rng.uniform(0, 1, S)
        mask = np.ones((S, K), dtype=bool)
        beta = rng.uniform(0.5, 9.0, (5, K))
        theta, w = dirichlet_quadrature(beta, nodes)
        m, q, _ = theta.shape
        expected = np.einsum("mq,mqs->ms", w, plan_values(P, C, P0, C0, mask, theta.reshape(m * q, K)).reshape(m, q, S))
        values, finite = expected_plan_values(P, C, P0, C0, mask, *stick_rules(beta, nodes))
        assert finite and values.tobytes() == expected.tobytes()
    P[:, S - 1] = 0.0
    P[:, S - 1, S - 1] = 1.0  # the last state loops forever
    assert not expected_plan_values(P, C, np.zeros((S, S + 1)), C0, mask, *stick_rules(beta, nodes))[1]

"""The fitting mathematics against theory: the Dirichlet-multinomial against the beta-binomial,
the mixture quantiles against Beta's, the permutation test and the posterior-predictive runs
check on data built to pass and to fail."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special, stats

from hrcopt.humans.fitting import (
    FitError,
    beta_mixture_interval,
    digamma_rise,
    dirichlet_multinomial_logpmf,
    fit_population,
    learning_test,
    log_rising,
    posterior_predictive,
    predictive_dirichlet,
)


def test_the_dirichlet_multinomial_of_two_actions_is_the_beta_binomial():
    for n1, n2, a, b in ((3, 5, 0.7, 2.0), (0, 4, 1.0, 1.0), (10, 0, 5.0, 0.3)):
        ours = dirichlet_multinomial_logpmf(np.array([n1, n2]), np.array([a, b]))
        # betabinom's pmf counts the unordered outcomes: one sequence is that over the binomial coefficient
        theirs = stats.betabinom.logpmf(n1, n1 + n2, a, b) - math.log(special.comb(n1 + n2, n1))
        assert float(ours) == pytest.approx(theirs, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("x", [1e-3, 0.5, 3.0, 99.0, 100.5, 150.0, 1e3, 1e5, 1e8, 1e12, 1e15, 1e23])
def test_log_gamma_and_digamma_differences_hold_for_any_concentration(x):
    """log Gamma(x + n) - log Gamma(x) = sum_j log(x + j) and digamma(x + n) - digamma(x) =
    sum_j 1 / (x + j) for integer n, summed exactly (math.fsum): the plain differences of
    gammaln lose every digit at x = 1e23 (participants all alike)."""
    for n in (0, 1, 2, 7, 50, 400, 3000):
        rising = math.fsum(math.log(x) + math.log1p(j / x) for j in range(n))
        assert float(log_rising(x, n)) == pytest.approx(rising, rel=1e-13, abs=1e-13)
        derivative = math.fsum(1.0 / (x + j) for j in range(n))
        assert float(digamma_rise(x, n)) == pytest.approx(derivative, rel=1e-9, abs=1e-300)


def test_participants_all_alike_give_a_finite_concentration():
    """Six participants whose counts are no more spread than a multinomial's: the likelihood
    is flat in the concentration A as A grows and the prior 1 / (1 + A)^2 makes the posterior
    decay, so the mode is moderate. (The plain gammaln differences made the log posterior
    jump by thousands at A = 1e17 and the optimiser stop at A = 1e23.)"""
    counts = np.array([[4, 8, 0], [7, 3, 2], [9, 3, 0], [6, 3, 3], [5, 6, 1], [6, 4, 2]])
    post = fit_population(counts, ("g", "w", "b"), np.random.default_rng(2), proposal_draws=4000, kept_draws=400)
    assert 1.0 < post.mode.sum() < 1e3
    assert np.median(post.concentration_draws) < 1e4 and post.ess > 400
    mean, iv = post.participant(counts[0])
    assert np.all(iv[0] < mean) and np.all(mean < iv[1])


def test_the_mixture_interval_of_one_dirichlet_is_its_beta_quantiles():
    c = np.array([[3.0, 5.0, 2.0]])
    iv = beta_mixture_interval(c, 0.9)
    for a in range(3):
        rest = c.sum() - c[0, a]
        assert iv[0, a] == pytest.approx(stats.beta.ppf(0.05, c[0, a], rest), abs=1e-9)
        assert iv[1, a] == pytest.approx(stats.beta.ppf(0.95, c[0, a], rest), abs=1e-9)


def test_the_population_is_recovered_from_many_participants():
    rng = np.random.default_rng(4)
    alpha = np.array([6.0, 2.0, 2.0])
    theta = rng.dirichlet(alpha, 400)
    counts = np.array([rng.multinomial(30, t) for t in theta])
    post = fit_population(counts, ("g", "w", "b"), rng)
    assert post.ess > 2000
    lo, hi = post.interval(post.mean_draws, 0.99)
    assert np.all(lo <= alpha / alpha.sum()) and np.all(alpha / alpha.sum() <= hi)
    a_lo, a_hi = post.interval(post.concentration_draws, 0.99)
    assert a_lo <= alpha.sum() <= a_hi
    assert post.mean_probabilities == pytest.approx(alpha / alpha.sum(), abs=0.03)
    # the predictive Dirichlet keeps the mean, and a known alpha is itself
    assert predictive_dirichlet(post.draws) / predictive_dirichlet(post.draws).sum() == pytest.approx(post.mean_probabilities)
    assert predictive_dirichlet(alpha[None]) == pytest.approx(alpha)


def test_a_participant_posterior_is_shrunk_towards_the_population():
    rng = np.random.default_rng(1)
    counts = np.array([[8, 1, 1]] * 10 + [[0, 0, 10]])
    post = fit_population(counts, ("g", "w", "b"), rng)
    mean, iv = post.participant(counts[-1])
    assert 0 < mean[0] < 0.5 and mean[2] > 0.5  # between the participant's own 0 and the population's 0.8
    assert iv[0, 2] < 10 / 10 and iv[1, 0] > 0


def test_bad_counts_raise_our_error():
    rng = np.random.default_rng(0)
    for counts, message in ((np.zeros((3, 3)), "nothing to fit"), (np.array([[1, -1, 2]]), "integers"),
                            (np.ones((2, 2)), "table")):
        with pytest.raises(FitError, match=message):
            fit_population(counts, ("g", "w", "b"), rng)
    with pytest.raises(FitError, match="Generator"):
        fit_population(np.ones((2, 3)), ("g", "w", "b"), 3)  # type: ignore[arg-type]


def test_the_learning_test_finds_a_planted_trend_and_no_trend_in_iid_data():
    rng = np.random.default_rng(3)
    groups, hits_iid, hits_trend, turn = [], [], [], []
    for person in range(20):
        p = rng.uniform(0.3, 0.7)
        for k in range(1, 16):
            groups.append(person)
            turn.append(k)
            hits_iid.append(int(rng.random() < p))
            hits_trend.append(int(rng.random() < min(0.95, 0.2 + 0.05 * k)))
    none = learning_test(groups, hits_iid, turn, "g", "turn", np.random.default_rng(0), 2000)
    trend = learning_test(groups, hits_trend, turn, "g", "turn", np.random.default_rng(0), 2000)
    assert none.p_value > 0.05
    assert trend.p_value < 0.001 and trend.slope == pytest.approx(0.05, abs=0.015)
    assert sum(n for _, n, _ in trend.by_value) == len(turn)


def test_the_runs_check_flags_sticky_participants():
    from hrcopt.humans.fitting import fit_population

    rng = np.random.default_rng(7)
    sticky = [[np.repeat(rng.integers(0, 3, 4), 5)] for _ in range(15)]  # runs of five equal actions
    iid = [[rng.integers(0, 3, 20)] for _ in range(15)]
    for sequences, flagged in ((sticky, True), (iid, False)):
        counts = np.array([np.bincount(s[0], minlength=3) for s in sequences])
        post = fit_population(counts, ("g", "w", "b"), rng)
        checks = {c.name: c for c in posterior_predictive(post, counts, sequences, rng, 300)}
        assert (checks["runs"].p_value < 0.01) is flagged
        assert 0 <= checks["dispersion"].p_value <= 1

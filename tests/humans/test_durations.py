"""The duration fit against theory: the classical Student-t and chi-square intervals without a
limit (the weak prior moves them by less than the tolerance), a truncated lognormal recovered,
a proper posterior where the flat prior's is improper (the ridge of a truncated likelihood),
and the credible intervals' coverage at a small sample with a limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hrcopt.humans.durations import fit_lognormal
from hrcopt.humans.fitting import FitError


@pytest.mark.parametrize("n, tolerance", [(60, 0.015), (400, 3e-3)])
def test_lognormal_intervals_without_a_limit_are_the_classical_ones(n, tolerance):
    """Under the flat prior in (mu, log sigma) the posterior is the classical one; the weak prior
    moves it by a fraction of an observation's weight: 2 % of sigma at n = 60, nothing at 400."""
    rng = np.random.default_rng(2)
    d = np.exp(1.7 + 0.5 * rng.standard_normal(n))
    fit = fit_lognormal("g", d, None, 0.0, 0.9, rng, bootstrap=0, grid=401)
    x = np.log(d)
    n, m, s = x.size, x.mean(), x.std(ddof=1)
    t = stats.t.ppf(0.95, n - 1) * s / math.sqrt(n)
    assert fit.mu_interval == pytest.approx((m - t, m + t), abs=tolerance / 2)
    # sigma^2 | data ~ (n - 1) s^2 / chi2_{n-1}
    lo = math.sqrt((n - 1) * s**2 / stats.chi2.ppf(0.95, n - 1))
    hi = math.sqrt((n - 1) * s**2 / stats.chi2.ppf(0.05, n - 1))
    assert fit.sigma_interval == pytest.approx((lo, hi), abs=tolerance)
    assert not fit.truncated and fit.censored == 0 and fit.warnings == ()


#: 15 moves, all under the 20 s limit, densest near it: the truncated likelihood's ridge. Under
#: the flat prior the fit reported a median of 1288 s with a mean interval of 41 s to 6e6 s (and
#: no warning); the proper prior keeps the posterior where the durations are.
RIDGE = [2.15, 2.74, 3.46, 7.16, 8.83, 12.6, 13.35, 13.38, 14.33, 14.75, 14.86, 15.12, 18.89, 19.52, 19.92]


def test_the_ridge_of_a_truncated_likelihood_gives_a_median_inside_the_data():
    fit = fit_lognormal("g", RIDGE, [20.0] * len(RIDGE), 2.0, 0.9, np.random.default_rng(1), bootstrap=50)
    assert min(RIDGE) <= fit.median_s <= max(RIDGE)
    assert fit.mean_interval[1] < 1e3 and fit.warnings == ()
    assert fit.document()["prior"] == {"mu": "Normal(log 5 s, 1.5^2)", "log_sigma": "Normal(log 0.4, 0.4^2)"}


def test_a_median_outside_the_durations_is_flagged():
    """Moves that crowd at the limit: the lognormal puts its median beyond every duration seen,
    and the check says so."""
    d = [12.0, 15.5, 17.0, 18.2, 18.9, 19.3, 19.6, 19.8, 19.9, 19.95]
    fit = fit_lognormal("g", d, [20.0] * len(d), 2.0, 0.9, None, bootstrap=0)
    assert fit.median_s > max(d)
    assert len(fit.warnings) == 1 and "outside the observed durations" in fit.warnings[0]
    assert fit.document()["warnings"] == list(fit.warnings)


def test_a_duration_above_its_limit_is_refused():
    with pytest.raises(FitError, match="30 s is above its turn limit 20 s"):
        fit_lognormal("g", [3.0, 4.0, 30.0], [20.0] * 3, 0.0, bootstrap=0)


@pytest.mark.slow
def test_small_samples_with_a_limit_have_their_coverage():
    """200 studies of 15 moves of a lognormal (median 7 s, sigma 0.4) recorded under a 20 s limit
    with a 2 s grace: the 90 % intervals of mu and sigma hold the truth 90 % of the time, within
    2.5 binomial standard errors (4.2 of 200). The flat prior's covered 168 and 169 of 200."""
    from hrcopt.humans.durations import _draw_recorded

    rng = np.random.default_rng(7)
    mu, sigma = math.log(7.0), 0.4
    limits = np.full(15, 20.0)
    hits = np.zeros(2, dtype=int)
    for _ in range(200):
        d = _draw_recorded(mu, sigma, limits, 2.0, rng)
        fit = fit_lognormal("g", d, limits, 2.0, 0.9, None, bootstrap=0, grid=121)
        hits += [fit.mu_interval[0] <= mu <= fit.mu_interval[1], fit.sigma_interval[0] <= sigma <= fit.sigma_interval[1]]
    assert np.all(np.abs(hits - 180) <= 2.5 * math.sqrt(200 * 0.9 * 0.1)), hits


@pytest.mark.slow
def test_a_truncated_lognormal_is_recovered_and_checked():
    rng = np.random.default_rng(5)
    mu, sigma, limit, grace = math.log(12.0), 0.6, 20.0, 2.0
    d = np.exp(mu + sigma * rng.standard_normal(800))
    d = np.minimum(d[d <= limit + grace], limit)  # what the study records
    fit = fit_lognormal("g", d, [limit] * d.size, grace, 0.99, rng, bootstrap=30)
    assert fit.truncated and fit.censored > 0
    assert fit.mu_interval[0] <= mu <= fit.mu_interval[1]
    assert fit.sigma_interval[0] <= sigma <= fit.sigma_interval[1]
    naive = np.log(d).std()
    assert naive < sigma - 0.05  # the truncation matters: ignoring it would be wrong
    assert fit.ks_pvalue > 0.01
    # a gamma sample is not lognormal: the check says so
    g = rng.gamma(1.0, 5.0, 600) + 0.01
    bad = fit_lognormal("w", g, None, 0.0, 0.9, rng, bootstrap=30)
    assert bad.ks_pvalue < 0.05


def test_bad_durations_raise_our_error():
    with pytest.raises(FitError, match="at least 3"):
        fit_lognormal("g", [1.0, 2.0])
    with pytest.raises(FitError, match="> 0"):
        fit_lognormal("g", [1.0, 0.0, 2.0], bootstrap=0)
    with pytest.raises(FitError, match="level"):
        fit_lognormal("g", [1.0, 3.0, 2.0], level=1.5, bootstrap=0)

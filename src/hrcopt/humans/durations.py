"""The human's action durations of Sec. 5.4.1's model, fitted to recorded turns: a lognormal
per action, on plain arrays.

A turn not played within the turn limit L (plus the network grace) is a timeout, so an
action's recorded durations are truncated at that point, and a move arriving in the grace is
recorded as lasting L (censored). The likelihood of (mu, sigma) is then

    prod_exact phi((log d - mu) / sigma) / (sigma d)  prod_censored P(L <= D <= L + grace)
        / P(D <= L + grace)^n.

**The prior** (:data:`DURATION_PRIOR`), on the log-duration scale, weakly informative and
proper: mu ~ Normal(log 5 s, 1.5^2) (a median between 0.26 s and 95 s with 95 % probability:
a human action of a collaborative task) and log sigma ~ Normal(log 0.4, 0.4^2) (sigma between
0.18 and 0.88: an action's 90th percentile between 1.3 and 3.1 times its median, the spread of
human decision and motor times). Under a flat prior the truncated likelihood does not vanish
along a ridge to large mu and sigma (a median far above the limit, with a spread that puts the
observed durations in the lower tail): the posterior is then improper, and the interval a grid
reports is set by the grid's edge. The prior makes it proper and keeps the median where the
durations are; against n durations it weighs like a tenth of an observation on mu and a few
on sigma, so ordinary data are hardly moved (without a limit the intervals are the classical
Student-t and scaled-inverse-chi^2 ones to 1e-2 at n = 60), and at n = 15 with a limit the
90 % intervals cover the truth 90 % of the time.

The posterior is computed on a grid in (mu, log sigma) around its mode, spanning 8 Laplace
standard deviations each way and widened until its edge carries no mass (a posterior set by
the grid's edge is refused). The fit is checked by a Kolmogorov-Smirnov statistic of the
probability-integral transform with a parametric-bootstrap p-value (the parameters being
estimated, the textbook KS table would be wrong), and by a posterior-predictive check of the
median: a fitted median outside the observed durations is flagged (``warnings``).

Every random draw takes an explicit :class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from hrcopt.humans.fitting import DEFAULT_LEVEL, FitError, _check_level, _check_rng

__all__ = ["DURATION_PRIOR", "DurationPrior", "LognormalDuration", "LognormalFit", "fit_lognormal"]


@dataclass(frozen=True)
class DurationPrior:
    """mu ~ Normal(``mu``, ``mu_sd``^2), log sigma ~ Normal(``log_sigma``, ``log_sigma_sd``^2),
    independent (mu of log seconds)."""

    mu: float
    mu_sd: float
    log_sigma: float
    log_sigma_sd: float

    def log_density(self, mu: np.ndarray, log_sigma: np.ndarray) -> np.ndarray:
        return -0.5 * (((mu - self.mu) / self.mu_sd) ** 2 + ((log_sigma - self.log_sigma) / self.log_sigma_sd) ** 2)

    def document(self) -> dict:
        return {"mu": f"Normal(log {math.exp(self.mu):g} s, {self.mu_sd:g}^2)",
                "log_sigma": f"Normal(log {math.exp(self.log_sigma):g}, {self.log_sigma_sd:g}^2)"}


#: the weakly informative prior of the module docstring
DURATION_PRIOR = DurationPrior(math.log(5.0), 1.5, math.log(0.4), 0.4)
#: the grid's half-width in Laplace standard deviations, the widenings tried, and the largest
#: posterior mass its outer ring may carry
GRID_SPAN = 8.0
GRID_WIDENINGS = 6
EDGE_MASS = 1e-6


@dataclass(frozen=True)
class LognormalDuration:
    """An action's duration D in seconds, log D ~ Normal(mu, sigma^2)."""

    mu: float
    sigma: float

    def __post_init__(self) -> None:
        for name in ("mu", "sigma"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FitError(f"a lognormal duration's {name} must be a finite number, got {v!r}")
        if self.sigma <= 0:
            raise FitError(f"a lognormal duration's sigma must be > 0, got {self.sigma!r}")

    @property
    def median_s(self) -> float:
        return math.exp(self.mu)

    @property
    def mean_s(self) -> float:
        """E[D] = exp(mu + sigma^2 / 2)."""
        return math.exp(self.mu + self.sigma**2 / 2)

    def sample(self, rng: np.random.Generator, size: int | None = None) -> np.ndarray | float:
        return np.exp(self.mu + self.sigma * rng.standard_normal(size)) if size is not None else \
            float(math.exp(self.mu + self.sigma * rng.standard_normal()))


@dataclass(frozen=True)
class LognormalFit:
    """A lognormal fitted to one action's durations: log D ~ Normal(mu, sigma^2).

    ``mu``, ``sigma``: posterior means; ``mu_interval``, ``sigma_interval``, ``mean_interval``
    (of E[D] = exp(mu + sigma^2 / 2)): central credible intervals at ``level``; ``n`` durations
    of which ``censored`` were recorded at the turn limit; ``ks`` the KS statistic of the
    probability-integral transform and ``ks_pvalue`` its parametric-bootstrap p-value;
    ``observed`` the smallest and largest duration; ``warnings`` what the checks flag."""

    action: str
    n: int
    censored: int
    mu: float
    sigma: float
    mu_interval: tuple[float, float]
    sigma_interval: tuple[float, float]
    mean_interval: tuple[float, float]
    level: float
    ks: float
    ks_pvalue: float
    bootstrap: int
    truncated: bool
    observed: tuple[float, float] = (math.nan, math.nan)
    warnings: tuple[str, ...] = ()

    @property
    def distribution(self) -> LognormalDuration:
        """The lognormal at the posterior means of mu and sigma."""
        return LognormalDuration(self.mu, self.sigma)

    @property
    def median_s(self) -> float:
        return self.distribution.median_s

    @property
    def mean_s(self) -> float:
        return self.distribution.mean_s

    def document(self) -> dict:
        return {"action": self.action, "distribution": "lognormal", "n": self.n, "censored_at_limit": self.censored,
                "truncated_at_limit": self.truncated, "prior": DURATION_PRIOR.document(), "mu": self.mu, "sigma": self.sigma,
                "mu_interval": list(self.mu_interval), "sigma_interval": list(self.sigma_interval),
                "median_s": self.median_s, "mean_s": self.mean_s, "mean_s_interval": list(self.mean_interval), "level": self.level,
                "observed_s": list(self.observed), "warnings": list(self.warnings),
                "check": {"statistic": "Kolmogorov-Smirnov of the probability-integral transform", "ks": self.ks,
                          "p_value": None if math.isnan(self.ks_pvalue) else self.ks_pvalue, "bootstrap": self.bootstrap}}


_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


def _lognormal_loglik(mu: np.ndarray, sigma: np.ndarray, logs: np.ndarray, cens_lo: np.ndarray, cens_hi: np.ndarray,
                      trunc: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """The log-likelihood at (mu, sigma) (broadcast arrays) of durations whose logs are ``logs``:
    an exact observation has density phi((x - mu) / sigma) / (sigma D); a censored one lies in
    [log L, log(L + grace)]; each one is divided by P(D <= L + grace) (``trunc``, inf: none)."""
    mu = np.asarray(mu, dtype=float)[..., None]
    sigma = np.asarray(sigma, dtype=float)[..., None]
    x, lo, hi, top = logs[exact], cens_lo[~exact], cens_hi[~exact], trunc[np.isfinite(trunc)]
    z = (x - mu) / sigma
    total = (-0.5 * z**2 - _LOG_SQRT_2PI - np.log(sigma) - x).sum(axis=-1)
    if lo.size:  # log(Phi(b) - Phi(a)) from the log CDFs: the far tails do not underflow to 0
        upper, lower = special.log_ndtr((hi - mu) / sigma), special.log_ndtr((lo - mu) / sigma)
        with np.errstate(divide="ignore"):
            total = total + (upper + np.log(-np.expm1(np.minimum(lower - upper, -1e-300)))).sum(axis=-1)
    if top.size:
        total = total - special.log_ndtr((top - mu) / sigma).sum(axis=-1)
    return total


def _log_posterior(mu: np.ndarray, log_sigma: np.ndarray, data: tuple) -> np.ndarray:  # noqa: ANN001
    return _lognormal_loglik(mu, np.exp(log_sigma), *data) + DURATION_PRIOR.log_density(np.asarray(mu), np.asarray(log_sigma))


def _lognormal_mode(logs, cens_lo, cens_hi, trunc, exact) -> tuple[float, float]:  # noqa: ANN001
    """The posterior mode (mu, sigma) under :data:`DURATION_PRIOR`."""
    x = logs[exact] if exact.any() else cens_lo
    start = [float(np.mean(x)), math.log(max(float(np.std(x)), 0.05))]
    data = (logs, cens_lo, cens_hi, trunc, exact)
    res = optimize.minimize(lambda p: -float(_log_posterior(p[0], p[1], data)), start, method="Nelder-Mead",
                            options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 4000})
    return float(res.x[0]), float(math.exp(res.x[1]))


def _laplace_sd(mode: tuple[float, float], data: tuple) -> tuple[float, float]:
    """The marginal standard deviations of mu and log sigma at the mode (the inverse of the
    numeric Hessian of the log posterior)."""
    p = np.array([mode[0], math.log(mode[1])])
    h = np.empty((2, 2))
    step = 1e-4
    f = lambda q: float(_log_posterior(q[0], q[1], data))  # noqa: E731
    for i in range(2):
        for j in range(2):
            ei, ej = np.eye(2)[i] * step, np.eye(2)[j] * step
            h[i, j] = (f(p + ei + ej) - f(p + ei - ej) - f(p - ei + ej) + f(p - ei - ej)) / (4 * step * step)
    try:
        cov = np.linalg.inv(-h)
    except np.linalg.LinAlgError:
        cov = np.diag([DURATION_PRIOR.mu_sd**2, DURATION_PRIOR.log_sigma_sd**2])
    sd = np.sqrt(np.clip(np.diag(cov), 1e-8, None))
    if not np.all(np.isfinite(sd)):
        sd = np.array([DURATION_PRIOR.mu_sd, DURATION_PRIOR.log_sigma_sd])
    return float(sd[0]), float(sd[1])


def _pit(mu: float, sigma: float, logs, cens_lo, cens_hi, trunc, exact) -> np.ndarray:  # noqa: ANN001
    """The fitted CDF (truncated) at each exact observation."""
    top = np.where(np.isfinite(trunc), special.ndtr((trunc - mu) / sigma), 1.0)
    return (special.ndtr((logs - mu) / sigma) / top)[exact]


def _ks(u: np.ndarray) -> float:
    u = np.sort(u)
    n = u.size
    if n == 0:
        return 0.0
    k = np.arange(1, n + 1)
    return float(max(np.max(k / n - u), np.max(u - (k - 1) / n)))


def _grid_posterior(action: str, mode: tuple[float, float], data: tuple, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The posterior on a ``grid`` x ``grid`` grid in (mu, log sigma) around the mode, widened
    until its outer ring carries less than :data:`EDGE_MASS` (else FitError): (mu, log sigma,
    normalised weights)."""
    sd_mu, sd_ls = _laplace_sd(mode, data)
    centre = (mode[0], math.log(mode[1]))
    for widening in range(GRID_WIDENINGS):
        half = GRID_SPAN * 2.0**widening
        mus = np.linspace(centre[0] - half * sd_mu, centre[0] + half * sd_mu, grid)
        lss = np.linspace(centre[1] - half * sd_ls, centre[1] + half * sd_ls, grid)
        M, LS = np.meshgrid(mus, lss, indexing="ij")
        logpost = np.concatenate([_log_posterior(M[k:k + 16], LS[k:k + 16], data) for k in range(0, grid, 16)])
        post = np.exp(logpost - logpost.max())
        post /= post.sum()
        ring = post[0].sum() + post[-1].sum() + post[1:-1, 0].sum() + post[1:-1, -1].sum()
        if ring < EDGE_MASS:
            return M, LS, post
    raise FitError(f"action {action!r}: the duration posterior still has {ring:.2g} of its mass at the edge of a grid of "
                   f"+-{half:g} standard deviations: its intervals would be set by the grid, not by the data")


def fit_lognormal(action: str, durations: Sequence[float], limits: Sequence[float] | None = None, grace: float = 0.0,
                  level: float = DEFAULT_LEVEL, rng: np.random.Generator | None = None, bootstrap: int = 200,
                  grid: int = 241) -> LognormalFit:
    """The lognormal of one action's ``durations`` (seconds, > 0). ``limits`` per duration: the
    turn limit L of its session (None or inf: no limit); a duration >= L is censored in
    [L, L + ``grace``] and every duration truncated at L + grace (see the module docstring).
    The posterior (:data:`DURATION_PRIOR`) on a ``grid`` x ``grid`` grid; the check by
    ``bootstrap`` parametric-bootstrap replications drawn with ``rng``."""
    level = _check_level(level)
    d = np.asarray(durations, dtype=float)
    if d.ndim != 1 or d.size < 3:
        raise FitError(f"a duration fit of action {action!r} needs at least 3 durations, got {d.size}")
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise FitError(f"durations of action {action!r} must be finite numbers of seconds > 0")
    L = np.full(d.size, np.inf) if limits is None else np.asarray([np.inf if x is None else float(x) for x in limits])
    if L.shape != d.shape:
        raise FitError(f"one limit per duration: {d.size} durations and {L.size} limits")
    if grace < 0 or not math.isfinite(grace):
        raise FitError(f"grace must be a number of seconds >= 0, got {grace!r}")
    if np.any(d > L + grace + 1e-9):
        k = int(np.flatnonzero(d > L + grace + 1e-9)[0])
        raise FitError(f"action {action!r}: a duration of {d[k]:g} s is above its turn limit {L[k]:g} s (+ {grace:g} s grace): "
                       "a move that long is a timeout, not a duration")
    exact = ~(d >= L - 1e-9)
    logs = np.log(d)
    cens_lo = np.log(np.where(np.isfinite(L), L, 1.0))
    cens_hi = np.log(np.where(np.isfinite(L), L + grace, 1.0)) if grace > 0 else cens_lo + 1e-9
    trunc = np.where(np.isfinite(L), np.log(L + grace), np.inf)
    if exact.sum() < 2:
        raise FitError(f"action {action!r}: fewer than 2 durations below the turn limit; no lognormal can be fitted")
    truncated = bool(np.isfinite(trunc).any())
    data = (logs, cens_lo, cens_hi, trunc, exact)
    mode = _lognormal_mode(*data)
    M, LS, post = _grid_posterior(action, mode, data, grid)
    sig = np.exp(LS)
    with np.errstate(over="ignore"):
        mean_d = np.exp(M + sig**2 / 2)
    mu_mean, s_mean = float((post * M).sum()), float((post * sig).sum())

    def interval(values: np.ndarray) -> tuple[float, float]:
        order = np.argsort(values, axis=None)
        v = values.ravel()[order]
        c = np.cumsum(post.ravel()[order])
        lo, hi = np.interp([(1 - level) / 2, (1 + level) / 2], c, v)
        return float(lo), float(hi)

    u = _pit(*mode, *data)
    ks = _ks(u)
    pvalue = float("nan")
    if bootstrap:
        rng = _check_rng(rng)
        exceed = 0
        for _ in range(int(bootstrap)):
            sim = _draw_recorded(*mode, L, grace, rng)
            e = ~(sim >= L - 1e-9)
            if e.sum() < 2:
                continue
            replicate = (np.log(sim), cens_lo, cens_hi, trunc, e)
            exceed += _ks(_pit(*_lognormal_mode(*replicate), *replicate)) >= ks
        pvalue = (1 + exceed) / (1 + int(bootstrap))
    observed = (float(d.min()), float(d.max()))
    warnings = []
    median = math.exp(mu_mean)
    if not observed[0] <= median <= observed[1]:
        warnings.append(f"the fitted median {median:.3g} s lies outside the observed durations ({observed[0]:.3g} - "
                        f"{observed[1]:.3g} s): the data say little about this action's durations")
    return LognormalFit(action, int(d.size), int((~exact).sum()), mu_mean, s_mean, interval(M), interval(sig), interval(mean_d),
                        level, ks, pvalue, int(bootstrap), truncated, observed, tuple(warnings))


def _draw_recorded(mu: float, sigma: float, limits: np.ndarray, grace: float, rng: np.random.Generator) -> np.ndarray:
    """Durations as the study records them: lognormal, truncated at L + grace (a longer turn is
    a timeout, not this action), and capped at L."""
    finite = np.isfinite(limits)
    top = np.where(finite, special.ndtr((np.log(np.where(finite, limits + grace, 1.0)) - mu) / sigma), 1.0)
    u = np.maximum(rng.random(limits.size) * top, 1e-300)
    return np.minimum(np.exp(mu + sigma * special.ndtri(u)), limits)

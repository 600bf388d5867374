"""Fitting the human model of Sec. 5.4.1 to recorded turns: the action probabilities of a
population, on plain arrays (the durations: :mod:`hrcopt.humans.durations`).

The paper's human draws each action i.i.d. with P(A_h,g) = I1, P(A_h,w) = I2, P(A_h,b) = I3,
"variable from one participant to another" (Sec. 5.4.1), and never measures them. Here they
are measured, for any task's human (K actions):

* **Action probabilities** (:func:`fit_population`): a hierarchical Dirichlet-multinomial.
  Participant i has probabilities theta_i ~ Dirichlet(alpha), alpha = A m (m the population's
  mean probabilities, A its concentration: how alike the participants are), and their counts
  n_i | theta_i ~ Multinomial. The Dirichlet is conjugate, so every theta_i integrates out
  exactly: the marginal of n_i is the Dirichlet-multinomial DM(n_i | alpha), and the posterior
  of the K hyperparameters is known up to a constant, in closed form. It is computed by
  importance sampling from a Student-t (4 degrees of freedom) centred at its mode with the
  mode's curvature (Laplace) as scale: consistent, with a computable effective sample size
  (reported), no tuning and no Markov chain; an MCMC library (PyMC) would sample K + N (K - 1)
  parameters to reach the same K-dimensional answer. Hyperpriors: m ~ Dirichlet(1, ..., 1)
  (uniform on the simplex) and p(A) = 1 / (1 + A)^2 (proper, heavy-tailed, median 1). Each
  participant's posterior is then exactly a mixture of Dirichlet(alpha_s + n_i) over the
  hyperparameter draws alpha_s; its marginals are mixtures of Beta distributions, whose
  quantiles are found by bisection on the mixture's CDF (no sampling error beyond the draws).
  The log Gamma and digamma differences of the likelihood and its gradient are taken without
  cancellation (:func:`log_rising`, :func:`digamma_rise`): participants who are all alike push
  A towards large values, where the plain differences are noise.
* **Learning across a session** (:func:`learning_test`): whether I1 moves with the turn index
  or the puzzle order, by a permutation test of the within-participant covariance (under the
  paper's i.i.d. human the actions of one participant are exchangeable), with the pooled
  within-participant slope as the effect size.
* **Posterior-predictive checks** (:func:`posterior_predictive`): the between-participant
  dispersion, the largest participant share of each action (both against replications from
  the fitted population) and the number of runs within sessions (against i.i.d. replications
  of each participant's own posterior): a model that describes the data makes them unsurprising.

Every random draw takes an explicit :class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, special, stats

from hrcopt.errors import HrcoptError

__all__ = [
    "DEFAULT_LEVEL", "FitError", "LearningTest", "PopulationPosterior", "PredictiveCheck", "beta_mixture_interval", "digamma_rise",
    "dirichlet_multinomial_logpmf", "fit_population", "learning_test", "log_rising", "posterior_predictive",
    "predictive_dirichlet",
]

DEFAULT_LEVEL = 0.9
#: importance draws of the population posterior, and the equally weighted draws kept
PROPOSAL_DRAWS = 20_000
KEPT_DRAWS = 2_000
#: hyperparameter draws over which a participant's posterior mixture is inverted
MIXTURE_DRAWS = 500
#: Student-t proposal's degrees of freedom and scale inflation
PROPOSAL_DF = 4.0
PROPOSAL_SCALE = 1.3


class FitError(HrcoptError):
    """Data that cannot be fitted (no turns, a negative count, a duration that is not a number)."""


def _check_level(level: float) -> float:
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0.0 < float(level) < 1.0:
        raise FitError(f"the credible level must be a number in (0, 1), e.g. 0.9, got {level!r}")
    return float(level)


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise FitError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


# -- the Dirichlet-multinomial ------------------------------------------------------------------
def dirichlet_multinomial_logpmf(counts: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """log P(the sequence of actions with these counts | alpha) under theta ~ Dirichlet(alpha),
    actions i.i.d. given theta: log G(A) - log G(N + A) + sum_a [log G(n_a + alpha_a) - log G(alpha_a)]
    (the multinomial coefficient, the same for every alpha, is left out). ``counts`` [..., K],
    ``alpha`` [..., K] broadcast; the result sums over the last axis."""
    counts = np.asarray(counts, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    total = alpha.sum(axis=-1)
    n = counts.sum(axis=-1)
    return -log_rising(total, n) + log_rising(alpha, counts).sum(axis=-1)


#: above this, log Gamma and digamma differences are taken from their asymptotic series
ASYMPTOTIC_ABOVE = 100.0


def log_rising(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """log Gamma(x + n) - log Gamma(x) (x > 0, n >= 0), without the cancellation of the plain
    difference: for x of 1e15 (participants all alike) ``gammaln(x + n) - gammaln(x)`` has an
    error of about 1 in the 16th digit of 1e16, i.e. of order 1, and for 1e23 of order 1e9.
    Above :data:`ASYMPTOTIC_ABOVE` it is Stirling's series written in differences:
    (x - 1/2) log1p(n / x) + n log(x + n) - n - n / (12 x (x + n)) + the 1/(360 x^3) term
    (error below 1e-13 there)."""
    x, n = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(n, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        plain = special.gammaln(x + n) - special.gammaln(x)
        y = x + n
        series = ((x - 0.5) * np.log1p(n / x) + n * np.log(y) - n - n / (12.0 * x * y)
                  + (1.0 / x**3 - 1.0 / y**3) / 360.0)
    return np.where(x > ASYMPTOTIC_ABOVE, series, plain)


def digamma_rise(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """digamma(x + n) - digamma(x), the derivative of :func:`log_rising` in x, by the same
    asymptotic series above :data:`ASYMPTOTIC_ABOVE`: log1p(n / x) + n / (2 x (x + n)) +
    (1 / (12 x^2) - 1 / (12 (x + n)^2)) (error below 1e-10 there)."""
    x, n = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(n, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        plain = special.digamma(x + n) - special.digamma(x)
        y = x + n
        series = np.log1p(n / x) + n / (2.0 * x * y) + n * (x + y) / (12.0 * x**2 * y**2)
    return np.where(x > ASYMPTOTIC_ABOVE, series, plain)


def _alpha_of(phi: np.ndarray) -> np.ndarray:
    """alpha = A m from phi = (log A, z_1..z_{K-1}), m the additive-log-ratio inverse of z (z_K = 0)."""
    phi = np.atleast_2d(phi)
    z = np.concatenate([phi[:, 1:], np.zeros((phi.shape[0], 1))], axis=1)
    z = z - z.max(axis=1, keepdims=True)
    m = np.exp(z)
    m /= m.sum(axis=1, keepdims=True)
    return np.exp(phi[:, :1]) * m


def _log_posterior(phi: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The log posterior density of phi (up to a constant): the data's Dirichlet-multinomial
    likelihood, the uniform Dirichlet prior on m (its density in z: prod m_a) and p(A) = 1/(1+A)^2
    (its density in log A: A / (1 + A)^2)."""
    phi = np.atleast_2d(phi)
    alpha = _alpha_of(phi)
    total = alpha.sum(axis=1)
    m = alpha / total[:, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        like = dirichlet_multinomial_logpmf(counts[None, :, :], alpha[:, None, :]).sum(axis=1)
        log_a = phi[:, 0]
        prior = np.log(m).sum(axis=1) + log_a - 2.0 * np.logaddexp(0.0, log_a)
    out = like + prior
    return np.where(np.isfinite(out), out, -np.inf)


def _gradient(phi: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """d log posterior / d phi (analytic: digammas through the chain rule)."""
    alpha = _alpha_of(phi)[0]
    total = alpha.sum()
    m = alpha / total
    n = counts.sum(axis=1)
    d_alpha = -digamma_rise(total, n)[:, None] + digamma_rise(alpha, counts)
    d_alpha = d_alpha.sum(axis=0)
    K = alpha.size
    grad = np.empty(K)
    grad[0] = float(d_alpha @ alpha) + 1.0 - 2.0 * total / (1.0 + total)
    for b in range(K - 1):
        d = alpha * ((np.arange(K) == b) - m[b])  # d alpha_a / d z_b
        grad[b + 1] = float(d_alpha @ d) + 1.0 - K * m[b]
    return grad


@dataclass(frozen=True)
class PopulationPosterior:
    """The posterior of the population's Dirichlet(alpha) over the human's action probabilities:
    ``draws`` [S, K] of alpha, equally weighted; ``mode`` its maximum a posteriori point; the
    importance sampler's effective sample size ``ess`` out of ``proposal_draws``."""

    actions: tuple[str, ...]
    draws: np.ndarray
    mode: np.ndarray
    ess: float
    proposal_draws: int
    method: str = "hierarchical Dirichlet-multinomial, Student-t importance sampling at the Laplace mode"

    @property
    def concentration_draws(self) -> np.ndarray:
        """A = sum_a alpha_a per draw: large when participants are alike."""
        return self.draws.sum(axis=1)

    @property
    def mean_draws(self) -> np.ndarray:
        """m = alpha / A per draw: the population's mean probabilities."""
        return self.draws / self.draws.sum(axis=1, keepdims=True)

    @property
    def mean_probabilities(self) -> np.ndarray:
        """E[m | data]: the action probabilities of a participant drawn at random (posterior mean)."""
        return self.mean_draws.mean(axis=0)

    def interval(self, values: np.ndarray, level: float = DEFAULT_LEVEL) -> np.ndarray:
        """Central credible interval of each column of ``values`` (draws on axis 0)."""
        level = _check_level(level)
        return np.quantile(values, [(1 - level) / 2, (1 + level) / 2], axis=0)

    def participant(self, counts: Sequence[int], level: float = DEFAULT_LEVEL) -> tuple[np.ndarray, np.ndarray]:
        """One participant's posterior given their counts: the mean of each probability and its
        central credible interval [2, K], from the mixture of Dirichlet(alpha_s + n) over the
        draws (exact mixture quantiles)."""
        mean, interval = self.participants(np.asarray(counts, dtype=float)[None, :], level)
        return mean[0], interval[:, 0]

    def participants(self, counts: np.ndarray, level: float = DEFAULT_LEVEL) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`participant` for every row of ``counts`` [P, K]: means [P, K], intervals [2, P, K]."""
        n = np.asarray(counts, dtype=float)
        post = self.draws[None, :, :] + n[:, None, :]
        mean = (post / post.sum(axis=2, keepdims=True)).mean(axis=1)
        return mean, beta_mixture_interval(post, level)

    def new_participant(self, level: float = DEFAULT_LEVEL) -> tuple[np.ndarray, np.ndarray]:
        """The probabilities of a participant not yet seen (the posterior predictive): mean and
        central interval, the spread of the population with its uncertainty."""
        return self.participant(np.zeros(len(self.actions)), level)

    def predictive_dirichlet(self) -> np.ndarray:
        """:func:`predictive_dirichlet` of the draws."""
        return predictive_dirichlet(self.draws)


def predictive_dirichlet(draws: np.ndarray) -> np.ndarray:
    """The one Dirichlet closest to the posterior predictive of a new participant's
    probabilities, a mixture of Dirichlet(alpha_s) over the draws [S, K]: the same mean, and the
    same total variance sum_a Var(theta_a) (a robot's prior must be one Dirichlet)."""
    d = np.asarray(draws, dtype=float)
    if d.shape[0] == 1:
        return d[0].copy()
    m = d / d.sum(axis=1, keepdims=True)
    total = d.sum(axis=1)
    mean = m.mean(axis=0)
    # Var(theta_a) = E[m_a (1 - m_a) / (A + 1)] + Var(m_a) (total variance over the draws)
    var = (m * (1 - m) / (total[:, None] + 1)).mean(axis=0) + m.var(axis=0)
    s = float((mean * (1 - mean)).sum() / var.sum()) - 1.0
    return mean * max(s, 1e-6)


def fit_population(counts: np.ndarray, actions: Sequence[str], rng: np.random.Generator,
                   proposal_draws: int = PROPOSAL_DRAWS, kept_draws: int = KEPT_DRAWS) -> PopulationPosterior:
    """The posterior of the hierarchical Dirichlet-multinomial (see the module docstring) from
    ``counts`` [participants, K], each row one participant's actions counted over the turns
    where all K actions were possible."""
    rng = _check_rng(rng)
    counts = np.asarray(counts)
    actions = tuple(actions)
    K = len(actions)
    if K < 2:
        raise FitError(f"a human needs at least two actions to fit, got {actions!r}")
    if counts.ndim != 2 or counts.shape[1] != K:
        raise FitError(f"counts must be a [participants, {K}] table (actions {', '.join(actions)}), got shape {counts.shape}")
    if counts.shape[0] == 0 or counts.sum() == 0:
        raise FitError("no participant has a turn where every action was possible: nothing to fit")
    if np.any(counts < 0) or not np.all(np.equal(np.mod(counts, 1), 0)):
        raise FitError("counts must be integers >= 0")
    counts = counts.astype(float)
    for name, value in (("proposal_draws", proposal_draws), ("kept_draws", kept_draws)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 10:
            raise FitError(f"{name} must be an integer >= 10, got {value!r}")
    # start: the pooled proportions and a moderate concentration
    pooled = (counts.sum(axis=0) + 1.0) / (counts.sum() + K)
    start = np.concatenate([[math.log(5.0)], np.log(pooled[:-1] / pooled[-1])])
    result = optimize.minimize(lambda p: -float(_log_posterior(p, counts)[0]), start,
                               jac=lambda p: -_gradient(p, counts), method="BFGS", options={"gtol": 1e-8, "maxiter": 2000})
    mode = result.x
    hessian = _numeric_hessian(lambda p: -_gradient(p, counts), mode)
    try:
        scale = np.linalg.inv(hessian)
        np.linalg.cholesky(scale)
    except np.linalg.LinAlgError:
        raise FitError("the population posterior has no proper curvature at its mode (is every count 0?)") from None
    scale = 0.5 * (scale + scale.T) * PROPOSAL_SCALE**2
    chol = np.linalg.cholesky(scale)
    z = rng.standard_normal((proposal_draws, K))
    chi = rng.chisquare(PROPOSAL_DF, proposal_draws)
    t = z * np.sqrt(PROPOSAL_DF / chi)[:, None]
    phi = mode[None, :] + t @ chol.T
    log_q = -0.5 * (PROPOSAL_DF + K) * np.log1p(np.sum(t**2, axis=1) / PROPOSAL_DF)
    log_p = np.concatenate([_log_posterior(phi[k:k + 2000], counts) for k in range(0, proposal_draws, 2000)])
    log_w = log_p - log_q
    log_w -= log_w.max()
    w = np.exp(log_w)
    w /= w.sum()
    ess = float(1.0 / np.sum(w**2))
    # systematic resampling to equally weighted draws
    positions = (rng.random() + np.arange(kept_draws)) / kept_draws
    picked = np.minimum(np.searchsorted(np.cumsum(w), positions), proposal_draws - 1)
    draws = _alpha_of(phi[picked])
    return PopulationPosterior(actions, draws, _alpha_of(mode)[0], ess, int(proposal_draws))


def _numeric_hessian(gradient, x: np.ndarray, step: float = 1e-5) -> np.ndarray:  # noqa: ANN001
    n = x.size
    h = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = step * max(1.0, abs(x[j]))
        h[:, j] = (gradient(x + e) - gradient(x - e)) / (2 * e[j])
    return 0.5 * (h + h.T)


def beta_mixture_interval(concentrations: np.ndarray, level: float = DEFAULT_LEVEL, mixture: int = MIXTURE_DRAWS) -> np.ndarray:
    """The central credible interval [2, ..., K] of each coordinate of a mixture (equal weights)
    of Dirichlet(concentrations[..., s, :]) distributions over the axis -2 (the draws; the first
    ``mixture`` of them are used): the marginal of coordinate a is the mixture of
    Beta(c_sa, C_s - c_sa), whose CDF F is inverted by Newton's method from the moment-matched
    Beta's quantile, kept inside a bisection bracket (to 1e-10 in F). Leading axes
    (participants, say) are kept: the result has shape [2, ..., K]."""
    level = _check_level(level)
    c = np.asarray(concentrations, dtype=float)[..., :mixture, :]
    rest = c.sum(axis=-1, keepdims=True) - c
    shape = c.shape[:-2] + c.shape[-1:]
    # the moment-matched Beta of each marginal: the starting point
    m = (c / (c + rest)).mean(axis=-2)
    v = (c * rest / ((c + rest) ** 2 * (c + rest + 1))).mean(axis=-2) + (c / (c + rest)).var(axis=-2)
    k = np.maximum(m * (1 - m) / np.maximum(v, 1e-300) - 1, 1e-6)
    log_beta = special.betaln(c, rest)
    out = np.empty((2, *shape))
    for row, target in enumerate(((1 - level) / 2, (1 + level) / 2)):
        x = np.clip(stats.beta.ppf(target, np.maximum(m * k, 1e-9), np.maximum((1 - m) * k, 1e-9)), 1e-12, 1 - 1e-12)
        lo, hi = np.zeros(shape), np.ones(shape)
        for _ in range(60):
            cdf = special.betainc(c, rest, x[..., None, :]).mean(axis=-2)
            gap = cdf - target
            lo = np.where(gap < 0, x, lo)
            hi = np.where(gap >= 0, x, hi)
            if np.all(np.abs(gap) < 1e-10):
                break
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                pdf = np.exp((c - 1) * np.log(x[..., None, :]) + (rest - 1) * np.log1p(-x[..., None, :]) - log_beta).mean(axis=-2)
                step = x - gap / pdf
            inside = np.isfinite(step) & (step > lo) & (step < hi)
            x = np.where(inside, step, 0.5 * (lo + hi))
        out[row] = x
    return out


# -- learning ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class LearningTest:
    """Whether the probability of ``action`` changes with ``against`` (turn index within a
    puzzle, or puzzle order) within participants: the pooled within-participant slope (change
    of P(action) per step) and the permutation p-value (two-sided); ``p_value`` None when
    the data cannot test it (``untestable`` says why: nothing to permute)."""

    action: str
    against: str
    slope: float
    statistic: float
    p_value: float | None
    permutations: int
    turns: int
    participants: int
    by_value: tuple[tuple[int, int, int], ...] = field(default=())  # (value, turns, times the action)
    untestable: str = ""

    @property
    def verdict(self) -> str:
        """``p = 0.123``, or ``not testable (why)``."""
        return f"not testable ({self.untestable})" if self.p_value is None else f"p = {self.p_value:.3f}"

    def document(self) -> dict:
        return {"action": self.action, "against": self.against, "slope_per_step": self.slope, "statistic": self.statistic,
                "p_value": self.p_value, "untestable": self.untestable or None, "permutations": self.permutations, "turns": self.turns,
                "participants": self.participants,
                "by_value": [{"value": v, "turns": n, "count": k, "share": k / n if n else None} for v, n, k in self.by_value]}


def learning_test(groups: Sequence[int], hits: Sequence[int], covariate: Sequence[float], action: str, against: str,
                  rng: np.random.Generator, permutations: int = 5000) -> LearningTest:
    """The permutation test of Sec. 5.4.1's i.i.d. assumption against learning: ``hits[t]`` is 1
    when turn t's action is ``action``, ``groups[t]`` its participant, ``covariate[t]`` the turn
    index or puzzle order. Statistic: sum_i sum_t (x_it - mean_i x) z_it; null distribution: the
    actions permuted within each participant (``permutations`` times, with ``rng``)."""
    rng = _check_rng(rng)
    g = np.asarray(groups)
    x = np.asarray(hits, dtype=float)
    z = np.asarray(covariate, dtype=float)
    if not (g.shape == x.shape == z.shape) or g.ndim != 1:
        raise FitError("groups, hits and covariate must be three sequences of the same length")
    if x.size == 0:
        raise FitError("no turn to test")
    _, gi = np.unique(g, return_inverse=True)
    n_groups = int(gi.max()) + 1
    size = np.bincount(gi, minlength=n_groups)
    zc = z - (np.bincount(gi, z, n_groups) / size)[gi]
    xc = x - (np.bincount(gi, x, n_groups) / size)[gi]
    stat = float(xc @ zc)
    denominator = float(zc @ zc)
    slope = stat / denominator if denominator > 0 else 0.0
    untestable = (f"the {against} does not vary within any participant" if denominator == 0 else
                  f"P({action}) has no variation within any participant to permute" if float(xc @ xc) == 0 else "")
    values = sorted({int(v) for v in z})
    by = tuple((v, int((z == v).sum()), int(x[z == v].sum())) for v in values)
    if untestable:
        return LearningTest(action, against, slope, stat, None, 0, int(x.size), n_groups, by, untestable)
    order = np.argsort(gi, kind="stable")
    starts = np.concatenate([[0], np.cumsum(size)])
    exceed = 0
    xs, zs = x[order], zc[order]
    for _ in range(int(permutations)):
        perm = np.empty_like(xs)
        keys = rng.random(xs.size)
        for k in range(n_groups):
            a, b = starts[k], starts[k + 1]
            perm[a:b] = xs[a:b][np.argsort(keys[a:b])]
        exceed += abs(float(perm @ zs)) >= abs(stat) - 1e-12
    p = (1 + exceed) / (1 + int(permutations))
    return LearningTest(action, against, slope, stat, float(p), int(permutations), int(x.size), n_groups, by)


# -- posterior-predictive checks ---------------------------------------------------------------------
@dataclass(frozen=True)
class PredictiveCheck:
    """One posterior-predictive check: the statistic's observed value, its replicated values'
    mean and central interval, and the posterior-predictive p-value P(T_rep >= T_obs)."""

    name: str
    description: str
    observed: float
    replicated_mean: float
    replicated_interval: tuple[float, float]
    p_value: float
    replicated: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    def document(self) -> dict:
        return {"name": self.name, "description": self.description, "observed": self.observed,
                "replicated_mean": self.replicated_mean, "replicated_interval": list(self.replicated_interval),
                "p_value": self.p_value}


def _dispersion(counts: np.ndarray) -> float:
    """sum_a sum_i N_i (p_ia - p_a)^2 / p_a: the participants' spread around the pooled shares."""
    n = counts.sum(axis=1)
    keep = n > 0
    counts, n = counts[keep], n[keep]
    pooled = counts.sum(axis=0) / counts.sum()
    shares = counts / n[:, None]
    ok = pooled > 0
    return float((n[:, None] * (shares[:, ok] - pooled[ok]) ** 2 / pooled[ok]).sum())


def _runs(sequences: Sequence[np.ndarray]) -> float:
    return float(sum(int(np.count_nonzero(s[1:] != s[:-1])) for s in sequences if s.size > 1))


def posterior_predictive(posterior: PopulationPosterior, counts: np.ndarray, sequences: Sequence[Sequence[np.ndarray]],
                         rng: np.random.Generator, replications: int = 1000, level: float = DEFAULT_LEVEL) -> list[PredictiveCheck]:
    """The checks of the module docstring: ``counts`` [participants, K] as fitted; ``sequences``
    per participant the action indices of each session's retained turns, in order."""
    rng = _check_rng(rng)
    level = _check_level(level)
    counts = np.asarray(counts, dtype=float)
    N = counts.sum(axis=1).astype(int)
    K = counts.shape[1]
    picks = rng.integers(0, posterior.draws.shape[0], replications)
    disp, shares, runs = np.empty(replications), np.empty((replications, K)), np.empty(replications)
    lengths = [[len(s) for s in person] for person in sequences]
    with_turns = N > 0
    for r, s in enumerate(picks):
        alpha = posterior.draws[s]
        theta = rng.dirichlet(alpha, size=counts.shape[0])
        rep = np.array([rng.multinomial(n, t) for n, t in zip(N, theta)])
        disp[r] = _dispersion(rep)
        shares[r] = (rep[with_turns] / N[with_turns, None]).max(axis=0)
        own = [rng.dirichlet(alpha + c) for c in counts]
        runs[r] = _runs([rng.choice(K, size=n, p=own[i]) for i, person in enumerate(lengths) for n in person if n > 0])
    observed_shares = (counts[with_turns] / N[with_turns, None]).max(axis=0)
    lo, hi = (1 - level) / 2, (1 + level) / 2

    def check(name: str, description: str, obs: float, rep: np.ndarray, two_sided: bool = False) -> PredictiveCheck:
        upper = float(np.mean(rep >= obs - 1e-12))
        p = min(1.0, 2 * min(upper, float(np.mean(rep <= obs + 1e-12)))) if two_sided else upper
        q = np.quantile(rep, [lo, hi])
        return PredictiveCheck(name, description, float(obs), float(rep.mean()), (float(q[0]), float(q[1])), p, rep)

    out = [check("dispersion", "the participants' spread around the pooled action shares "
                 "(sum_a sum_i N_i (p_ia - p_a)^2 / p_a): is the Dirichlet's heterogeneity right?", _dispersion(counts), disp)]
    for a, name in enumerate(posterior.actions):
        out.append(check(f"largest_share_{name}", f"the largest participant share of {name!r}", observed_shares[a], shares[:, a]))
    out.append(check("runs", "action changes between consecutive turns of a session (two-sided): are a participant's "
                     "actions i.i.d. (Sec. 5.4.1)?", _runs([np.asarray(s) for person in sequences for s in person]), runs, True))
    return out

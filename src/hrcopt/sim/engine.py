"""The paired Monte Carlo engine of the simulations (Sec. 5.4.3, 5.4.4).

Each point (a human model in a configuration: cubes, durations) plays ``games`` games with the
robot policy (C3 by default) and, with the paired design of the authors' script, replays each
game's human sequence against the baseline (C1 by default): the baseline game of the same index
uses the same human actions, drawing fresh ones only when it needs more. Both games are
therefore prefixes of one i.i.d. human stream, which is how the engine draws them.

Three implementations, all exact in distribution:

* :func:`play_game` / :func:`reference_point`: the readable reference, one Python loop per
  game following the paper step by step on :class:`~hrcopt.tasks.assembly.Board`. The tests
  compare the fast paths against it (statistically) and against the exact evaluator.
* The fast path (:func:`_progressive_kernel`, numba) for policies whose reactions answer b with
  c, w with g and g with g or w on a board without a wrong cube (the paper's C1, C2 and C3
  robots do): a b iteration leaves the board unchanged and every other iteration places one
  or two cubes, so a game is its
  sequence of at most ``cubes`` non-b human actions (g with probability I1 / (I1 + I2)) with
  a Geometric(I1 + I2) number of b's before each. Per game and slot the engine draws one
  uniform and inverts the slot's distribution (b count and g/w, see the kernel). No
  per-iteration loop, fixed width ``cubes``.
* A general vectorized step loop (:func:`_stepwise`, numpy over games) for any other policy,
  including state-dependent ones: at iteration t both games read the stream's t-th action.

Random numbers come only from the ``numpy.random.Generator`` built from the point's seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numba
import numpy as np

from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel, paper_grid
from hrcopt.sim.policy import ReactionPolicy, board_transitions, case_policy, check_cubes
from hrcopt.sim.result import PointResult
from hrcopt.tasks.assembly import Board, Durations

__all__ = [
    "GameRecord", "play_game", "reference_point", "simulate_point", "simulate_config", "point_seed",
    "check_games", "as_generator", "MAX_ITERATIONS",
]

MAX_ITERATIONS = 1_000_000


# ---------------------------------------------------------------------------------------------
# input checks and seeds
# ---------------------------------------------------------------------------------------------
def check_games(games: object) -> int:
    if isinstance(games, bool) or not isinstance(games, (int, np.integer)) or int(games) < 1:
        raise InvalidGameError(f"games must be an integer >= 1, got {games!r}")
    return int(games)


def _check_inputs(cubes: object, durations: object, model: object) -> tuple[int, Durations, HumanModel]:
    cubes = check_cubes(cubes)
    if not isinstance(durations, Durations):
        raise InvalidGameError(f"durations must be a hrcopt.tasks.assembly.Durations, got {type(durations).__name__}")
    if not isinstance(model, HumanModel):
        raise InvalidGameError(f"model must be a hrcopt.humans.HumanModel, got {type(model).__name__}")
    return cubes, durations, model


def as_generator(seed: int | np.random.SeedSequence | np.random.Generator | None) -> np.random.Generator:
    """A Generator from an int, a SeedSequence or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.Generator(np.random.PCG64(seed))
    if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and int(seed) >= 0:
        return np.random.Generator(np.random.PCG64(seed))
    raise InvalidGameError(f"seed must be a non-negative integer, a SeedSequence or a Generator, got {seed!r}")


def _millis(t: float) -> int:
    return int(round(float(t) * 1000))


def point_seed(seed: int, cubes: int, durations: Durations, index: int) -> np.random.SeedSequence:
    """The SeedSequence of one point, keyed by (seed, cubes, durations, point index): the durations
    stand for the ratio (they are the ratio's t_h and t_r, in ms). A point's numbers depend on
    nothing else, so they are the same however the sweep is split across workers."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or int(seed) < 0:
        raise InvalidGameError(f"seed must be a non-negative integer, got {seed!r}")
    key = [int(seed), int(cubes), *(_millis(t) for t in durations.human), *(_millis(t) for t in durations.robot), int(index)]
    return np.random.SeedSequence(key)


# ---------------------------------------------------------------------------------------------
# the readable reference
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GameRecord:
    """One played game: total time, the human actions used, errors (b's) and iterations."""

    time: float
    human_actions: tuple[str, ...]
    robot_actions: tuple[str | None, ...] = field(default=())

    @property
    def actions(self) -> int:
        return len(self.human_actions)

    @property
    def errors(self) -> int:
        return sum(a == "b" for a in self.human_actions)

    @property
    def error_ratio(self) -> float:
        """N_he / N_ha of Eq. 17 for this game."""
        return self.errors / self.actions


def play_game(cubes: int, durations: Durations, policy: ReactionPolicy, model: HumanModel | None = None,
              rng: np.random.Generator | None = None, replay: Sequence[str] = (),
              max_iterations: int = MAX_ITERATIONS) -> GameRecord:
    """Play one game step by step (Sec. 5.4): the human acts (replaying ``replay`` first, then
    drawing from ``model`` with ``rng``); a good action places a cube, and if that completes
    the puzzle the game ends at once; otherwise the robot reacts by ``policy`` in the board
    state of the iteration's start, and its action changes the board (g places, c corrects)."""
    cubes = check_cubes(cubes)
    policy = policy.with_cubes(cubes) if policy.cubes != cubes else policy
    board = Board(cubes)
    time = 0.0
    humans: list[str] = []
    robots: list[str | None] = []
    source = iter(replay)
    while not board.complete:
        if len(humans) >= max_iterations:
            raise InvalidGameError(f"the game did not finish within {max_iterations} iterations")
        h = next(source, None)
        if h is None:
            if model is None or rng is None:
                raise InvalidGameError(f"the human sequence ended after {len(humans)} actions with the puzzle unfinished")
            h = model.sample(rng)
        elif h not in HUMAN_ACTIONS:
            raise UnknownActionError(f"unknown human action {h!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
        humans.append(h)
        start = board
        board = board.after_human(h)
        time += durations.human_time(h)
        if board.complete:
            robots.append(None)
            break
        r = policy.reaction(start.placed, start.wrong, h)
        robots.append(r)
        board = board.after_robot(r)
        time += durations.robot_time(r)
    return GameRecord(time, tuple(humans), tuple(robots))


def _stats(times: np.ndarray) -> tuple[float, float, float, float]:
    return float(np.mean(times)), float(np.std(times)), float(np.min(times)), float(np.max(times))


def reference_point(cubes: int, durations: Durations, model: HumanModel, games: int, seed=None,
                    policy: ReactionPolicy | None = None, baseline: ReactionPolicy | None = None) -> PointResult:
    """The paper's procedure, game by game: C3 (``policy``) draws its human actions, the C1
    (``baseline``) game of the same index replays them and draws fresh ones if it needs more."""
    cubes, durations, model = _check_inputs(cubes, durations, model)
    games = check_games(games)
    rng = as_generator(seed)
    policy = policy if policy is not None else case_policy("C3", cubes, durations, model)
    baseline = baseline if baseline is not None else case_policy("C1", cubes, durations)
    t3 = np.empty(games)
    t1 = np.empty(games)
    ratios = np.empty(games)
    for k in range(games):
        first = play_game(cubes, durations, policy, model, rng)
        second = play_game(cubes, durations, baseline, model, rng, replay=first.human_actions)
        t3[k], t1[k], ratios[k] = first.time, second.time, first.error_ratio
    return PointResult.from_stats(model.i1, model.i2, games, _stats(t3), _stats(t1), float(ratios.mean()))


# ---------------------------------------------------------------------------------------------
# the fast path
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _progressive_kernel(u, i1, i3, th, tr, r_g_a, r_g_b):  # pragma: no cover - compiled
    """Play both games of every pair from one uniform per (game, slot).

    A slot is the run b^k x (k b's, then x = g or w): P(k, x) = I3^k (I1 or I2). With
    v = 1 - u in (0, 1], k = floor(log v / log I3) (v in (I3^(k+1), I3^k]) and, within that
    interval, the position (v - I3^(k+1)) / (I3^k - I3^(k+1)) is uniform and independent of k:
    x = g when it is <= I1 / (I1 + I2). For k = 0 this is plain inversion of (I3 | I1 | I2).
    ``r_g_*``: the robot's answer to g (0 = g, 1 = w) of the policy (a) and the baseline (b);
    w is answered by g and b by c. Returns per-game times of (a), of (b), and (a)'s N_he/N_ha.
    """
    games, width = u.shape
    time_a = np.empty(games)
    time_b = np.empty(games)
    ratio_a = np.empty(games)
    p = 1.0 - i3
    log_i3 = np.log(i3) if i3 > 0.0 else -np.inf
    q_g = i1 / p
    by_log = i3 > 0.6  # E[b's per slot] = I3 / (1 - I3) > 1.5: invert by log
    t_b = th[2] + tr[2]  # a human b answered by c
    t_w = th[1] + tr[0]  # a human w answered by g
    same = r_g_a == r_g_b  # the same policy plays the same stream: one game, twice
    for i in range(games):
        placed_a = 0
        placed_b = 0
        ta = 0.0
        tb = 0.0
        errors = 0
        actions = 0
        if same:
            placed_b = width
        for j in range(width):
            if placed_a >= width and placed_b >= width:
                break
            v = 1.0 - u[i, j]
            if v > i3:
                nb = 0
                good = v - i3 <= i1
            else:
                if by_log:
                    nb = int(np.floor(np.log(v) / log_i3))
                    hi = np.exp(nb * log_i3)
                    if v > hi:  # rounding at an interval's edge
                        nb -= 1
                        hi = np.exp(nb * log_i3)
                    lo = hi * i3
                    if v <= lo:
                        nb += 1
                        hi, lo = lo, lo * i3
                else:  # few b's expected: walk down the intervals
                    nb = 1
                    hi = i3
                    lo = i3 * i3
                    while v <= lo:
                        nb += 1
                        hi = lo
                        lo = lo * i3
                good = (v - lo) <= q_g * (hi - lo)
            if placed_a < width:
                ta += nb * t_b
                errors += nb
                actions += nb + 1
                if good:
                    placed_a += 1
                    if placed_a >= width:
                        ta += th[0]
                    else:
                        ta += th[0] + tr[r_g_a]
                        if r_g_a == 0:
                            placed_a += 1
                else:
                    ta += t_w
                    placed_a += 1
            if placed_b < width:
                tb += nb * t_b
                if good:
                    placed_b += 1
                    if placed_b >= width:
                        tb += th[0]
                    else:
                        tb += th[0] + tr[r_g_b]
                        if r_g_b == 0:
                            placed_b += 1
                else:
                    tb += t_w
                    placed_b += 1
        time_a[i] = ta
        time_b[i] = ta if same else tb
        ratio_a[i] = errors / actions
    return time_a, time_b, ratio_a


@numba.njit(cache=True, nogil=True)
def _summary(x):  # pragma: no cover - compiled
    """mean, population std (two passes), min, max."""
    n = x.size
    s = 0.0
    lo = x[0]
    hi = x[0]
    for v in x:
        s += v
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    mean = s / n
    ss = 0.0
    for v in x:
        ss += (v - mean) * (v - mean)
    return mean, np.sqrt(ss / n), lo, hi


def _progressive(cubes: int, durations: Durations, model: HumanModel, games: int, rng: np.random.Generator,
                 r_g_a: int, r_g_b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u = rng.random((games, cubes))
    p = model.as_array() / model.as_array().sum()
    i3 = float(p[2]) if p[2] > 1e-12 else 0.0
    th = np.asarray(durations.human, dtype=np.float64)
    tr = np.asarray(durations.robot, dtype=np.float64)
    return _progressive_kernel(u, float(p[0]), i3, th, tr, r_g_a, r_g_b)


# ---------------------------------------------------------------------------------------------
# the general step loop
# ---------------------------------------------------------------------------------------------
def _stepwise(cubes: int, durations: Durations, model: HumanModel, games: int, rng: np.random.Generator,
              policy: ReactionPolicy, baseline: ReactionPolicy, max_iterations: int = MAX_ITERATIONS):
    """Both games of every pair, one iteration at a time, vectorized over games."""
    from hrcopt.sim.exact import _reachable_and_live, build_chains

    # refuse a policy that can never finish (the loop would not end)
    _reachable_and_live(build_chains([cubes, cubes], [durations] * 2, [model] * 2, [policy, baseline]).matrix())
    bt = board_transitions(cubes)
    done = bt.done
    th = np.asarray(durations.human)
    tr = np.asarray(durations.robot)
    cut = np.cumsum(model.as_array() / model.as_array().sum())[:2]
    tables = [policy.table.reshape(2 * cubes, 3), baseline.table.reshape(2 * cubes, 3)]
    state = [np.zeros(games, dtype=np.int64), np.zeros(games, dtype=np.int64)]
    time = [np.zeros(games), np.zeros(games)]
    errors = np.zeros(games, dtype=np.int64)
    actions = np.zeros(games, dtype=np.int64)
    for _ in range(max_iterations):
        live = [state[0] != done, state[1] != done]
        if not (live[0].any() or live[1].any()):
            break
        h = np.searchsorted(cut, rng.random(games), side="right")
        actions += live[0]
        errors += live[0] & (h == 2)
        for k in (0, 1):
            idx = np.flatnonzero(live[k])
            s, a = state[k][idx], h[idx]
            after = bt.after_human[s, a]
            finished = after == done
            r = tables[k][s, a]
            state[k][idx] = np.where(finished, done, bt.after_robot[np.where(finished, 0, after), r])
            time[k][idx] += th[a] + np.where(finished, 0.0, tr[r])
    else:
        raise InvalidGameError(f"some games did not finish within {max_iterations} iterations")
    return time[0], time[1], errors / actions


# ---------------------------------------------------------------------------------------------
# public entry points
# ---------------------------------------------------------------------------------------------
def _fast_reaction(policy: ReactionPolicy) -> int | None:
    reactions = policy.progressive_reactions
    return None if reactions is None else reactions[0]


def simulate_point(cubes: int, durations: Durations, model: HumanModel, games: int = 10_000, seed=1,
                   policy: ReactionPolicy | None = None, baseline: ReactionPolicy | None = None) -> PointResult:
    """Paired Monte Carlo of one point: ``policy`` (default: the framework's C3 robot for this
    human) against ``baseline`` (default: C1), ``games`` pairs, seeded by ``seed`` (int,
    SeedSequence or Generator). The fast path is used when both policies allow it."""
    cubes, durations, model = _check_inputs(cubes, durations, model)
    games = check_games(games)
    rng = as_generator(seed)
    policy = case_policy("C3", cubes, durations, model) if policy is None else policy.with_cubes(cubes)
    baseline = case_policy("C1", cubes, durations) if baseline is None else baseline.with_cubes(cubes)
    ra, rb = _fast_reaction(policy), _fast_reaction(baseline)
    if ra is not None and rb is not None:
        ta, tb, ratio = _progressive(cubes, durations, model, games, rng, ra, rb)
    else:
        ta, tb, ratio = _stepwise(cubes, durations, model, games, rng, policy, baseline)
    return PointResult.from_stats(model.i1, model.i2, games, _summary(ta), _summary(tb), float(np.mean(ratio)))


def simulate_config(cubes: int, durations: Durations, models: Sequence[HumanModel] | None = None, games: int = 10_000,
                    seed: int = 1) -> list[PointResult]:
    """All points of a configuration (default: the paper's 65 models), C3 against C1, each
    seeded by :func:`point_seed` (seed, cubes, durations, point index)."""
    cubes = check_cubes(cubes)
    games = check_games(games)
    models = paper_grid() if models is None else tuple(models)
    if not models:
        raise InvalidGameError("the grid of human models is empty; expected at least one (I1, I2) point")
    return [simulate_point(cubes, durations, m, games, point_seed(seed, cubes, durations, k)) for k, m in enumerate(models)]

"""The adaptive robot: it does not know the human in advance and learns it while playing.

Before the first action the robot holds a Dirichlet prior over the human's (P(g), P(w),
P(b)) (:class:`hrcopt.humans.bayesian.DirichletHuman`). Each iteration it sees the human's
action, updates the posterior, and reacts as the robot it would be if the posterior mean
were the human (certainty equivalence):

* ``planner="C3"``: C3's choice between the C1 and C2 reactions (Eq. 14, 15), re-made every
  turn from the estimated I1, I2 (the framework's own robot, :func:`case_policy`).
* ``planner="optimal"``: the optimal state-dependent policy of :mod:`hrcopt.sim.optimal`,
  re-solved for the estimate, and its reaction in the current board state.

Estimates are rounded to ``resolution`` (0.01 by default) so that decisions are cached per
estimate: a game of 40 cubes solves at most a few hundred tiny MDPs.

The known-model counterpart (the same planner told the true I1, I2) plays the same human
stream (the paired design of the engine: both games read the stream's t-th action at their
t-th iteration), so the *regret* ``adaptive time - known-model time`` is estimated with low
variance, game by game. The known-model robot's expectation is also given exactly
(:func:`hrcopt.sim.exact.exact_time`).

Two implementations: :func:`play_adaptive_game`, the readable per-game loop on
:class:`~hrcopt.tasks.assembly.Board`, and :func:`simulate_adaptive`, vectorized over games
(numpy), which the tests compare to the loop game by game.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.humans.bayesian import DirichletHuman, model_of_key, rounded_key
from hrcopt.sim.engine import MAX_ITERATIONS, as_generator, check_games
from hrcopt.sim.exact import exact_time
from hrcopt.sim.optimal import TIME, AssemblyStructure, Objective, solve
from hrcopt.sim.policy import ReactionPolicy, board_transitions, case_policy, check_cubes
from hrcopt.tasks.assembly import ROBOT_ACTIONS, Board, Durations

PLANNERS = ("C3", "optimal")
STREAM_CHUNK = 64


@dataclass(frozen=True, eq=False)
class AdaptiveRobot:
    """A robot that estimates the human with a Dirichlet posterior and plans with ``planner``
    ("C3" or "optimal") on the estimate, rounded to ``resolution``. ``objective`` and
    ``correction`` are the optimal solver's (time to completion, immediate correction)."""

    cubes: int
    durations: Durations
    planner: str = "optimal"
    prior: DirichletHuman = field(default_factory=DirichletHuman)
    resolution: float = 0.01
    objective: Objective = TIME
    correction: str = "immediate"
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cubes", check_cubes(self.cubes))
        if self.planner not in PLANNERS:
            raise UnknownNameError(f"unknown planner {self.planner!r}; expected one of {', '.join(PLANNERS)}")
        if not isinstance(self.prior, DirichletHuman):
            raise InvalidGameError(f"prior must be a DirichletHuman, got {type(self.prior).__name__}")
        if self.prior.counts != (0, 0, 0):
            raise InvalidGameError(f"the prior must have no counts yet, got {self.prior.counts}; put them in alpha")
        rounded_key(np.zeros((1, 2)), self.resolution)  # checks the resolution

    @property
    def name(self) -> str:
        return f"adaptive {self.planner}"

    def _structure(self) -> AssemblyStructure:
        key = ("structure",)
        if key not in self._cache:
            self._cache[key] = AssemblyStructure(self.cubes, self.durations, self.objective, self.correction)
        return self._cache[key]

    def plan(self, model: HumanModel) -> np.ndarray:
        """The planner's ``table[placed, wrong, h]`` for a human believed to be ``model``."""
        if self.planner == "C3":
            return np.asarray(case_policy("C3", self.cubes, self.durations, model).table, dtype=np.int64)
        return solve(self.cubes, self.durations, model, self.objective, structure=self._structure(),
                     correction=self.correction).table

    def table_for_key(self, key: tuple[int, int]) -> np.ndarray:
        """The cached plan for a rounded estimate (integer key of :func:`rounded_key`)."""
        key = (int(key[0]), int(key[1]))
        table = self._cache.get(key)
        if table is None:
            table = self.plan(model_of_key(key, self.resolution))
            self._cache[key] = table
        return table

    def known_policy(self, model: HumanModel) -> ReactionPolicy:
        """The same planner told the true human: the known-model robot the regret compares to."""
        return ReactionPolicy(self.plan(model), f"known {self.planner}")

    def react(self, belief: DirichletHuman, board: Board, human_action: str) -> str:
        """The robot's action after ``human_action`` on ``board`` (the board at the start of
        the iteration), ``belief`` already including that action."""
        key = rounded_key(belief.mean[None, :], self.resolution)[0]
        table = self.table_for_key(tuple(key))
        return ROBOT_ACTIONS[int(table[board.placed, int(board.wrong), HUMAN_ACTIONS.index(human_action)])]


@dataclass(frozen=True)
class AdaptiveGame:
    """One game of the adaptive robot: total time, human actions, robot actions (None when the
    human's action completed the puzzle) and the final belief."""

    time: float
    human_actions: tuple[str, ...]
    robot_actions: tuple[str | None, ...]
    belief: DirichletHuman

    @property
    def errors(self) -> int:
        return sum(a == "b" for a in self.human_actions)


def play_adaptive_game(robot: AdaptiveRobot, human_actions: Sequence[str]) -> AdaptiveGame:
    """The readable reference: one game, the human's actions read in order from
    ``human_actions`` (which must be long enough), the robot updating its belief after each."""
    board = Board(robot.cubes)
    belief = robot.prior
    time = 0.0
    humans: list[str] = []
    robots: list[str | None] = []
    d = robot.durations
    for h in human_actions:
        belief = belief.update(h)
        humans.append(h)
        after = board.after_human(h)
        if after.complete:
            robots.append(None)
            return AdaptiveGame(time + d.human_time(h), tuple(humans), tuple(robots), belief)
        r = robot.react(belief, board, h)
        robots.append(r)
        time += d.human_time(h) + d.robot_time(r)
        board = after.after_robot(r)
        if board.complete:
            return AdaptiveGame(time, tuple(humans), tuple(robots), belief)
    raise InvalidGameError(f"the human sequence ended after {len(humans)} actions before the puzzle was complete")


class HumanStream:
    """The i.i.d. human actions of ``games`` games (Sec. 5.4.1), drawn in chunks of columns as
    the longest game needs them; the t-th column is the same whoever asks first, so two
    robots reading it play paired games."""

    def __init__(self, model: HumanModel, games: int, rng: np.random.Generator, chunk: int = STREAM_CHUNK) -> None:
        self.p = model.as_array() / model.as_array().sum()
        self.games = games
        self.rng = rng
        self.chunk = chunk
        self.columns = np.empty((games, 0), dtype=np.int64)

    def column(self, t: int) -> np.ndarray:
        while t >= self.columns.shape[1]:
            more = self.rng.choice(3, p=self.p, size=(self.games, self.chunk))
            self.columns = np.concatenate([self.columns, more], axis=1)
        return self.columns[:, t]


@dataclass(frozen=True)
class PlayedGames:
    """Per-game totals of many games: time (s), human errors, human actions (= iterations)."""

    time: np.ndarray
    errors: np.ndarray
    actions: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.time.mean())


def _play(cubes: int, durations: Durations, stream: HumanStream, table_of: object, prior: np.ndarray | None,
          resolution: float, max_iterations: int = MAX_ITERATIONS) -> PlayedGames:
    """Vectorized games against ``stream``. ``table_of`` is a fixed table[placed, wrong, h]
    (known-model robot) or an :class:`AdaptiveRobot` (``prior`` its alpha)."""
    games = stream.games
    bt = board_transitions(cubes)
    done_state = bt.done
    th = np.array(durations.human)
    tr = np.array(durations.robot)
    state = np.zeros(games, dtype=np.int64)
    finished = np.zeros(games, dtype=bool)
    time = np.zeros(games)
    errors = np.zeros(games, dtype=np.int64)
    actions = np.zeros(games, dtype=np.int64)
    counts = np.zeros((games, 3))
    adaptive = isinstance(table_of, AdaptiveRobot)
    fixed = None if adaptive else np.asarray(table_of, dtype=np.int64).reshape(2 * cubes, 3)
    rows = np.arange(games)
    for t in range(max_iterations):
        live = rows[~finished]
        if live.size == 0:
            return PlayedGames(time, errors, actions)
        h = stream.column(t)[live]
        s = state[live]
        counts[live, h] += 1
        time[live] += th[h]
        errors[live] += h == 2
        actions[live] += 1
        s1 = bt.after_human[s, h]
        cont = s1 != done_state
        ended = live[~cont]
        finished[ended] = True
        live, h, s, s1 = live[cont], h[cont], s[cont], s1[cont]
        if live.size == 0:
            continue
        if adaptive:
            post = counts[live] + prior
            keys = rounded_key(post / post.sum(axis=1, keepdims=True), resolution)
            uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
            tables = np.stack([table_of.table_for_key(tuple(k)).reshape(2 * cubes, 3) for k in uniq])
            r = tables[inverse.ravel(), s, h]
        else:
            r = fixed[s, h]
        time[live] += tr[r]
        s2 = bt.after_robot[s1, r]
        state[live] = s2
        finished[live[s2 == done_state]] = True
    raise InvalidGameError(f"some games did not complete the puzzle within {max_iterations} iterations")


@dataclass(frozen=True)
class AdaptiveResult:
    """An adaptive robot against its known-model counterpart on the same human streams.

    ``regret`` is the paired mean of (adaptive - known) times, ``regret_se`` its standard
    error; ``known_exact`` the known-model robot's exact expected time."""

    cubes: int
    model: HumanModel
    planner: str
    games: int
    adaptive: PlayedGames
    known: PlayedGames
    known_exact: float
    durations: Durations | None = None

    @property
    def regret(self) -> float:
        return float(np.mean(self.adaptive.time - self.known.time))

    @property
    def regret_se(self) -> float:
        diff = self.adaptive.time - self.known.time
        return float(diff.std(ddof=1) / np.sqrt(diff.size)) if diff.size > 1 else float("nan")

    @property
    def relative_regret(self) -> float:
        """Regret as a fraction of the known-model robot's exact expected time."""
        return self.regret / self.known_exact

    def row(self) -> dict[str, float | int | str | None]:
        d = self.durations
        return {
            "cubes": self.cubes, "ratio": None if d is None else d.robot[0] / d.human[0],
            "human_pass_time": None if d is None else d.human[1],
            "I1": self.model.i1, "I2": self.model.i2, "planner": self.planner, "games": self.games,
            "adaptive_mean": self.adaptive.mean, "adaptive_std": float(self.adaptive.time.std()),
            "known_mean": self.known.mean, "known_exact": self.known_exact,
            "regret": self.regret, "regret_se": self.regret_se, "relative_regret_pct": 100 * self.relative_regret,
            "adaptive_errors": float(self.adaptive.errors.mean()), "known_errors": float(self.known.errors.mean()),
        }


def simulate_adaptive(robot: AdaptiveRobot, model: HumanModel, games: int = 1000, seed=1,
                      max_iterations: int = MAX_ITERATIONS) -> AdaptiveResult:
    """``games`` paired games of the adaptive robot and of its known-model counterpart against
    the human ``model`` (vectorized over games; every draw from the seed's Generator)."""
    if not isinstance(robot, AdaptiveRobot):
        raise InvalidGameError(f"robot must be an AdaptiveRobot, got {type(robot).__name__}")
    if not isinstance(model, HumanModel):
        raise InvalidGameError(f"model must be a hrcopt.humans.HumanModel, got {type(model).__name__}")
    games = check_games(games)
    stream = HumanStream(model, games, as_generator(seed))
    known_policy = robot.known_policy(model)
    adaptive = _play(robot.cubes, robot.durations, stream, robot, np.array(robot.prior.alpha), robot.resolution, max_iterations)
    known = _play(robot.cubes, robot.durations, stream, known_policy.table, None, robot.resolution, max_iterations)
    known_exact, _ = exact_time(robot.cubes, robot.durations, model, known_policy)
    return AdaptiveResult(robot.cubes, model, robot.planner, games, adaptive, known, known_exact, robot.durations)


def regret_by_length(durations: Durations, model: HumanModel, cubes: Sequence[int] = (5, 10, 20, 40),
                     planner: str = "optimal", prior: DirichletHuman | None = None, games: int = 1000, seed=1,
                     resolution: float = 0.01, correction: str = "immediate") -> list[AdaptiveResult]:
    """The adaptive robot's regret for puzzles of increasing length: a longer game gives the
    robot more observations of the human per decision, so the relative regret shrinks."""
    out = []
    for k, n in enumerate(cubes):
        robot = AdaptiveRobot(n, durations, planner, prior or DirichletHuman(), resolution, correction=correction)
        out.append(simulate_adaptive(robot, model, games, np.random.SeedSequence([int(seed) if isinstance(seed, int) else 0, k])))
    return out


def adaptive_grid(cubes: Sequence[int] = (2, 3, 4, 5), ratios: Sequence[float] = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0),
                  pass_times: Sequence[float] = (0.0, 15.0), planner: str = "optimal", prior: DirichletHuman | None = None,
                  games: int = 500, seed: int = 1, resolution: float = 0.01, correction: str = "immediate",
                  models: Sequence[HumanModel] | None = None, log=None) -> list[AdaptiveResult]:
    """The adaptive robot over the paper's grid (Monte Carlo, paired with its known-model
    counterpart). Each point is seeded from (seed, cubes, ratio, pass time, model index), so a
    point's numbers do not depend on the rest of the grid. One robot (and its decision cache)
    per configuration."""
    from hrcopt.humans import paper_grid
    from hrcopt.sim.optimal import pass_durations

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidGameError(f"seed must be a non-negative integer, got {seed!r}")
    games = check_games(games)
    models = list(paper_grid() if models is None else models)
    out = []
    for t in pass_times:
        for n in cubes:
            for k in ratios:
                durations = pass_durations(Durations.from_ratio(k), t)
                robot = AdaptiveRobot(n, durations, planner, prior or DirichletHuman(), resolution, correction=correction)
                for i, m in enumerate(models):
                    ss = np.random.SeedSequence([int(seed), int(n), int(round(k * 1000)), int(round(t * 1000)), i])
                    out.append(simulate_adaptive(robot, m, games, ss))
                if log is not None:
                    log(f"adaptive {planner}: {n} cubes, 1:{k:g}, {t:g} s passes done")
    return out


__all__ = [
    "adaptive_grid", "AdaptiveGame", "AdaptiveResult", "AdaptiveRobot", "HumanStream", "PLANNERS", "PlayedGames", "play_adaptive_game",
    "regret_by_length", "simulate_adaptive",
]

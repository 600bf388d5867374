"""The Monte Carlo engine of any task (Sec. 5.4.3, 5.4.4), with the paired games of the
authors' script.

Every human draw inverts one uniform number (``inverse_draw``): game k's j-th human action
reads the j-th number of game k's stream. Two robots playing the same streams therefore face
the same humans: with the paper's i.i.d. human the second robot's game replays the first
game's human actions and draws fresh ones only when it needs more (Sec. 5.4.4: "we assumed
that human actions are constant, and we change merely the robot actions"), and for a human
whose probabilities depend on the state the pairing is by common random numbers.

Two implementations, equal game by game on the same streams:

* :func:`reference_games`: the readable reference, one game at a time through the core turn
  loop (:func:`hrcopt.core.task.play_task`), for any task, finite or not;
* :func:`play_games`: vectorised over games (numpy) on the task in array form
  (:class:`~hrcopt.methods.tabular.TaskTable`): per iteration, every live game walks its
  state's iteration tree at once.

The assembly task adds a compiled specialisation for the paper's robots
(:mod:`hrcopt.tasks.assembly.simulation`). Random numbers come only from the
``numpy.random.Generator`` built from the caller's ``seed``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrcopt.core.records import GameRecord
from hrcopt.core.task import Turn, by_agent, play_task
from hrcopt.errors import InvalidGameError
from hrcopt.humans import inverse_draw
from hrcopt.methods.tabular import CHANCE, DECISION, HUMAN_ACTIONS_MEASURE, LEAF, TaskTable

__all__ = ["MAX_ITERATIONS", "PlayedGames", "UniformStream", "as_generator", "check_games", "paired_games",
           "play_games", "reference_games"]

MAX_ITERATIONS = 1_000_000
STREAM_CHUNK = 64
ERRORS = "number_of_human_errors"
TIME = "time_to_completion"


def check_games(games: object) -> int:
    if isinstance(games, bool) or not isinstance(games, (int, np.integer)) or int(games) < 1:
        raise InvalidGameError(f"games must be an integer >= 1, got {games!r}")
    return int(games)


def as_generator(seed: int | np.random.SeedSequence | np.random.Generator | None) -> np.random.Generator:
    """A Generator from an int, a SeedSequence or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.Generator(np.random.PCG64(seed))
    if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and int(seed) >= 0:
        return np.random.Generator(np.random.PCG64(seed))
    raise InvalidGameError(f"seed must be a non-negative integer, a SeedSequence or a Generator, got {seed!r}")


class UniformStream:
    """The uniform numbers of ``games`` games' human draws, drawn in chunks of columns as the
    longest game needs them: column j is game k's j-th draw, the same whoever reads it first."""

    def __init__(self, games: int, rng: np.random.Generator, chunk: int = STREAM_CHUNK) -> None:
        self.games = check_games(games)
        self.rng = rng
        self.chunk = chunk
        self.columns = np.empty((self.games, 0))

    def _grow(self, width: int) -> None:
        while width > self.columns.shape[1]:
            self.columns = np.concatenate([self.columns, self.rng.random((self.games, self.chunk))], axis=1)

    def take(self, rows: np.ndarray, index: np.ndarray) -> np.ndarray:
        """u[rows[i], index[i]]."""
        if index.size:
            self._grow(int(index.max()) + 1)
        return self.columns[rows, index]

    def game(self, k: int):  # noqa: ANN201 - an iterator of floats
        """Game k's numbers, one after another (for the per-game reference)."""
        j = 0
        while True:
            self._grow(j + 1)
            yield float(self.columns[k, j])
            j += 1


@dataclass(frozen=True)
class PlayedGames:
    """Per-game totals of many games of one robot: ``time`` (s), the human's ``errors`` (N_he,
    moves with G < 0) and ``actions`` (N_ha), and the other ``measures`` requested (a metric
    whose game value is its largest iteration's, :attr:`Metric.largest`: that largest)."""

    time: np.ndarray
    errors: np.ndarray
    actions: np.ndarray
    measures: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def games(self) -> int:
        return int(self.time.size)

    @property
    def mean(self) -> float:
        return float(self.time.mean())

    @property
    def error_ratios(self) -> np.ndarray:
        """N_he / N_ha of every game (a game without a human action counts 0)."""
        return np.divide(self.errors, self.actions, out=np.zeros_like(self.time), where=self.actions > 0)

    @property
    def error_ratio(self) -> float:
        """mean over games of N_he / N_ha (Eq. 17's measured error probability)."""
        return float(np.mean(self.error_ratios))

    def summary(self) -> tuple[float, float, float, float]:
        """mean, population std (ddof = 0, as in the published tables), min, max of the time."""
        t = self.time
        return float(t.mean()), float(t.std()), float(t.min()), float(t.max())


Decider = Callable[[np.ndarray, np.ndarray], np.ndarray]
Observer = Callable[[np.ndarray, np.ndarray, np.ndarray], None]


def play_games(table: TaskTable, p: np.ndarray, policy: np.ndarray | Decider, stream: UniformStream,
               measures: Sequence[str] = (), max_iterations: int = MAX_ITERATIONS,
               observe: Observer | None = None, start: int = 0) -> PlayedGames:
    """Every game of ``stream`` played by the robot against the humans of ``p`` (chance
    probabilities), vectorised over games, from the table's state ``start`` (default the
    first). ``policy`` is a slot per decision node, or a function ``(games, nodes) -> slots``
    for a robot whose choice depends on the game (an adaptive one); ``observe(games, nodes,
    slots)`` is told every human draw."""
    if not callable(policy):
        fixed = table.check_policy(policy)

        def policy(games: np.ndarray, nodes: np.ndarray) -> np.ndarray:  # noqa: ARG001
            return fixed[nodes]

    games = stream.games
    cum = np.cumsum(p, axis=1)
    positive = p > 0
    last = np.where(positive.any(axis=1), p.shape[1] - 1 - np.argmax(positive[:, ::-1], axis=1), 0)
    width = np.array([len(x) for x in table.legal])
    time_of = table.measure(TIME)
    errors_of = table.measure(ERRORS)
    humans_of = table.measure(HUMAN_ACTIONS_MEASURE)
    extra = {m: table.iteration_values(m) for m in measures if m not in (TIME, ERRORS)}
    largest = {m for m in extra if table.largest(m)}  # a game's value: its largest iteration's
    state = np.full(games, start, dtype=np.int64)
    draws = np.zeros(games, dtype=np.int64)
    time = np.zeros(games)
    errors = np.zeros(games)
    actions = np.zeros(games)
    totals = {m: np.full(games, -np.inf) if m in largest else np.zeros(games) for m in extra}
    live = np.arange(games)
    done = table.done
    for _ in range(max_iterations):
        if live.size == 0:
            out = {m: totals[m] for m in extra}
            for m in measures:
                if m == TIME:
                    out[m] = time
                elif m == ERRORS:
                    out[m] = errors
            return PlayedGames(time, errors, actions, out)
        node = table.root[state[live]]
        while True:
            kind = table.kind[node]
            inner = kind != LEAF
            if not inner.any():
                break
            slot = np.zeros(node.size, dtype=np.int64)
            chance = np.flatnonzero(kind == CHANCE)
            if chance.size:
                g = live[chance]
                u = stream.take(g, draws[g])
                draws[g] += 1
                n = node[chance]
                slot[chance] = np.minimum((u[:, None] >= cum[n]).sum(axis=1), last[n])
                if observe is not None:
                    observe(g, n, slot[chance])
            decision = np.flatnonzero(kind == DECISION)
            if decision.size:
                slot[decision] = policy(live[decision], node[decision])
            at = np.flatnonzero(inner)
            s = np.minimum(slot[at], width[node[at]] - 1)
            node[at] = table.children[node[at], s]
        time[live] += time_of[node]
        errors[live] += errors_of[node]
        actions[live] += humans_of[node]
        for m, values in extra.items():
            if m in largest:
                totals[m][live] = np.maximum(totals[m][live], values[node])
            else:
                totals[m][live] += values[node]
        nxt = table.next_state[node]
        state[live] = nxt
        live = live[nxt != done]
    raise InvalidGameError(f"some games did not complete the task within {max_iterations} iterations")


def paired_games(table: TaskTable, p: np.ndarray, policies: Sequence[np.ndarray], games: int, seed: Any = 1,
                 measures: Sequence[str] = (), max_iterations: int = MAX_ITERATIONS, start: int = 0) -> list[PlayedGames]:
    """``games`` games of each robot policy against the same human streams (the paired games),
    seeded by ``seed`` (int, SeedSequence or Generator), from the table's state ``start``."""
    if not policies:
        raise InvalidGameError("paired_games needs at least one robot policy")
    from hrcopt.sim.exact import evaluate

    for policy in policies:
        evaluate(table, p, policy, start=start)  # refuses a policy that never completes the task (the loop would not end)
    stream = UniformStream(check_games(games), as_generator(seed))
    return [play_games(table, p, policy, stream, measures, max_iterations, start=start) for policy in policies]


def reference_games(task: Any, robots: Sequence[Callable[[Turn], str]], humans: Mapping[str, Any], games: int,
                    seed: Any = 1, max_iterations: int = MAX_ITERATIONS) -> list[list[GameRecord]]:
    """The readable reference: game by game through the core turn loop, each robot (a chooser)
    against the humans (name -> behaviour model) drawing from the same streams. Returns, per
    robot, the record of every game."""
    stream = UniformStream(check_games(games), as_generator(seed))
    out: list[list[GameRecord]] = []
    for robot in robots:
        records = []
        for k in range(stream.games):
            numbers = stream.game(k)

            def human(turn: Turn, numbers=numbers) -> str:  # noqa: ANN001
                agent = turn.iteration.agents[turn.agent]
                probabilities = humans[agent.name].action_probabilities(turn.start, agent)
                # restricted to the legal actions and renormalised, as TaskTable.chance_probabilities
                legal = {a: probabilities.get(a, 0.0) for a in turn.legal_actions()}
                total = sum(legal.values())
                return inverse_draw({a: x / total for a, x in legal.items()} if total > 0 else legal, next(numbers))

            choosers = {a.name: human for a in task.agents if a.kind == "human"}
            choosers.update({a.name: robot for a in task.agents if a.kind == "robot"})
            records.append(play_task(task, by_agent(choosers), max_iterations).record)
        out.append(records)
    return out

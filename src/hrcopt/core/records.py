"""What was played: the moves of an iteration and of a whole task (the environment's history
{E} of Eq. 1 as the agents changed it).

The turn loop (:mod:`hrcopt.core.task`) writes these records; the metric catalogue
(:mod:`hrcopt.metrics`) measures performance metrics {M} on them (time to completion, number of
human errors, effort, ...). A record holds plain values only, so any task produces the same
kind of record and every metric works on every task.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Move:
    """One action an agent carried out: its name, duration t_{A_{i,a}} (s), its task progress
    G_{A_{i,a}} (Table 2: 1, 0 or -1), the task units it completed (N_c of Eq. 15) and, for
    continuous actions, its value (the gutter's angle in degrees, Sec. 3)."""

    agent: str
    kind: Literal["human", "robot"]
    action: str
    duration: float
    progress: float
    units: float = 0.0
    value: float | None = None


@dataclass(frozen=True)
class IterationRecord:
    """The moves of one iteration k, in the order played; ``order`` says whether the agents
    acted one after another (the iteration lasts the sum of the durations) or at once (it lasts
    as long as the longest move). An iteration in which the task was completed before every
    agent acted holds only the moves played."""

    moves: tuple[Move, ...]
    order: Literal["sequential", "simultaneous"] = "sequential"

    @property
    def time(self) -> float:
        durations = [m.duration for m in self.moves]
        if not durations:
            return 0.0
        return max(durations) if self.order == "simultaneous" else sum(durations)

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(m.action for m in self.moves)


@dataclass(frozen=True)
class GameRecord:
    """A whole played task (one puzzle, one gutter episode): its iterations in order."""

    iterations: tuple[IterationRecord, ...]

    @property
    def moves(self) -> tuple[Move, ...]:
        return tuple(m for it in self.iterations for m in it.moves)

    @property
    def time(self) -> float:
        """The total time: the sum of the iteration times (Eq. 16's D of one game)."""
        return float(sum(it.time for it in self.iterations))

    def agents(self, kind: str | None = None) -> tuple[str, ...]:
        return tuple(dict.fromkeys(m.agent for m in self.moves if kind is None or m.kind == kind))

    def actions_of(self, agent: str) -> tuple[str, ...]:
        """The actions ``agent`` played, in order."""
        return tuple(m.action for m in self.moves if m.agent == agent)

"""Stackelberg leader-follower (Sec. 2.2): the leader commits to an action first; the followers
then play an equilibrium of what is left (for one follower: its best response, Eq. 9); the
leader picks the action whose induced outcome is best for it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, solution_from_cells
from hrcopt.strategies.nash import TOL, pure_nash_cells


@dataclass(frozen=True)
class Stackelberg:
    """Pure-strategy Stackelberg equilibrium with ``leader`` (default: the first agent).

    Ties among the followers' equilibria are broken in favour of the leader (the *strong*
    Stackelberg equilibrium), then by order; ``alternatives`` lists every leader action's
    induced outcome that reaches the leader's optimal utility."""

    name = "stackelberg"
    leader: str | None = None

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        nf = as_normal_form(game, given)
        leader = nf.agents.index(self.leader) if self.leader is not None else 0
        if self.leader is not None and self.leader not in nf.agents:
            raise InvalidGameError(f"unknown leader {self.leader!r}; agents are {', '.join(nf.agents)}")
        induced: list[tuple[float, tuple[int, ...]]] = []
        for s in range(nf.shape[leader]):
            keep = [list(range(n)) for n in nf.shape]
            keep[leader] = [s]
            follower_game = nf.restrict(keep)
            cells = pure_nash_cells(follower_game) if len(nf.agents) > 1 else [(0,)]
            if not cells:
                continue
            best = max(cells, key=lambda c: follower_game.payoffs[c][leader])
            full = tuple(keep[i][c] for i, c in enumerate(best))
            induced.append((float(nf.payoffs[full][leader]), full))
        if not induced:
            raise InvalidGameError("no leader action leaves the followers a pure equilibrium")
        top = max(v for v, _ in induced)
        return solution_from_cells(self.name, nf, [c for v, c in induced if v >= top - TOL])

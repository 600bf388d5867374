"""Dominance (Sec. 2.2): iterated elimination of strictly dominated pure strategies.

An action of agent i is strictly dominated when another of its actions gives i a strictly
higher utility against every remaining combination of the others' actions. Rounds of
elimination go on until nothing is dominated. Strict elimination never removes a pure Nash
equilibrium. In a one-agent decision (the robot reacting to an observed human action) the
survivors are exactly the actions of maximal utility, which is the "max" of Eq. 8.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hrcopt.methods.extensive import GameTree
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, solution_from_cells


def eliminate_dominated(game: NormalFormGame) -> list[list[int]]:
    """The strategies (indices into the original game) of each agent that survive iterated
    elimination of strictly dominated strategies."""
    keep = [list(range(n)) for n in game.shape]
    changed = True
    while changed:
        changed = False
        for i in range(len(game.agents)):
            sub = game.payoffs[np.ix_(*keep, [i])][..., 0]
            u = np.moveaxis(sub, i, 0).reshape(len(keep[i]), -1)
            dominated = {a for a in range(len(keep[i])) for b in range(len(keep[i])) if a != b and np.all(u[b] > u[a])}
            if dominated:
                keep[i] = [s for k, s in enumerate(keep[i]) if k not in dominated]
                changed = True
    return keep


class Dominance:
    """The profiles left after iterated strict elimination. ``alternatives`` lists every
    surviving profile (the product of the surviving strategies, which may hold several when
    nothing more is dominated); ``profile`` is the first of them in the strategies' order."""

    name = "dominance"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        nf = as_normal_form(game, given)
        keep = eliminate_dominated(nf)
        reduced = nf.restrict(keep)
        cells = [tuple(keep[i][c] for i, c in enumerate(cell)) for cell in reduced.profiles()]
        return solution_from_cells(self.name, nf, cells)

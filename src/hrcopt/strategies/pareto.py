"""Pareto optimality (Sec. 2.2): a profile is Pareto optimal when no other profile gives every
agent at least as much and one agent strictly more.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hrcopt.methods.extensive import GameTree
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, solution_from_cells


def pareto_cells(game: NormalFormGame) -> list[tuple[int, ...]]:
    """Every cell whose utility vector is not Pareto-dominated by another cell's."""
    cells = list(game.profiles())
    values = np.array([game.payoffs[c] for c in cells])
    optimal = []
    for k, v in enumerate(values):
        dominated = np.any(np.all(values >= v, axis=1) & np.any(values > v, axis=1))
        if not dominated:
            optimal.append(cells[k])
    return optimal


class Pareto:
    """Every Pareto-optimal profile in ``alternatives``. Several are usual; ``profile`` is the
    one with the largest sum of utilities (the utilitarian choice among them), ties broken by
    the strategies' order."""

    name = "pareto"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        nf = as_normal_form(game, given)
        cells = pareto_cells(nf)
        best = max(range(len(cells)), key=lambda k: (float(nf.payoffs[cells[k]].sum()), -k))
        cells.insert(0, cells.pop(best))
        return solution_from_cells(self.name, nf, cells)

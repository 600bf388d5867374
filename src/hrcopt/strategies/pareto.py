"""Pareto optimality (Sec. 2.2): a profile is Pareto optimal when no other profile gives every
agent at least as much and one agent strictly more.

* On a normal-form game the profiles are the cells: :func:`pareto_cells`.
* On a perfect-information tree the profiles are the agents' plans (an action at each of their
  nodes), and what a plan profile achieves is its outcome: a terminal node, or, through chance
  nodes, the lottery over terminal nodes whose value is the expectation. The Pareto-optimal
  outcomes of the tree are those no achievable outcome dominates. They are found on the tree
  itself (:func:`pareto_outcomes`), without listing plan profiles (the tree of two humans and
  a robot has 1.6 million of them, but 27 leaves): at a choice node the achievable outcomes
  are the union of the children's, at a chance node the probability-weighted sums of one
  outcome per child; an outcome dominated below a node stays dominated above it (a union or a
  weighted sum with positive weights keeps the domination), so each node keeps only its
  Pareto-optimal outcomes. This is the Pareto set of the induced normal form's cells (tested).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import numpy as np

from hrcopt.core.memo import Singleton
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree, TreeArrays
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, memoised, solution_from_cells, subgame_node

#: Comparisons of the pairwise test on a normal-form game (cells squared) above which it is refused.
MAX_PAIRS = 400_000_000
#: Combinations a chance node may form from its children's Pareto outcomes.
MAX_OUTCOMES = 1_000_000
TOL = 1e-12


def pareto_cells(game: NormalFormGame) -> list[tuple[int, ...]]:
    """Every cell whose utility vector is not Pareto-dominated by another cell's, in the cells'
    order. Refused (InvalidGameError naming the size) above :data:`MAX_PAIRS` comparisons."""
    cells = list(game.profiles())
    if len(cells) ** 2 > MAX_PAIRS:
        raise InvalidGameError(
            f"Pareto optimality on this normal form compares {len(cells) ** 2:,} pairs of its {len(cells):,} cells "
            f"(more than {MAX_PAIRS:,}); on a tree, use the 'pareto' strategy on the tree itself"
        )
    values = game.payoffs.reshape(len(cells), -1)
    return [cells[k] for k in np.flatnonzero(_undominated(values))]


def _undominated(values: np.ndarray) -> np.ndarray:
    """Which rows of ``values`` no other row Pareto-dominates (blocks of rows at a time)."""
    keep = np.ones(len(values), dtype=bool)
    for start in range(0, len(values), 512):
        block = values[start:start + 512]
        geq = np.all(values[None, :, :] >= block[:, None, :], axis=2)
        gt = np.any(values[None, :, :] > block[:, None, :], axis=2)
        keep[start:start + 512] = ~np.any(geq & gt, axis=1)
    return keep


Outcome = tuple[tuple[float, ...], int | None]  # (utilities, terminal node or None for a lottery)


def _frontier(outcomes: list[Outcome]) -> list[Outcome]:
    """The outcomes no other one dominates, in their order (equal vectors are all kept)."""
    if len(outcomes) <= 1:
        return outcomes
    values = np.array([v for v, _ in outcomes])
    keep = _undominated(values)
    return [o for o, k in zip(outcomes, keep) if k]


def pareto_outcomes(arrays: TreeArrays, node: int = 0) -> list[Outcome]:
    """The Pareto-optimal outcomes achievable in the subgame at ``node`` (see the module
    docstring): (utilities, terminal node), the terminal node None for a lottery (a chance node
    on the way). Refused (InvalidGameError naming the size) when a chance node would combine
    more than :data:`MAX_OUTCOMES` outcomes of its children."""
    agent, first, actions, probabilities, utilities = arrays.agent, arrays.first, arrays.actions, arrays.probabilities, arrays.utilities
    found: dict[int, list[Outcome]] = {}
    for x in reversed(arrays.subtree(node)):
        if agent[x] < 0:
            found[x] = [(utilities[x], x)]
            continue
        f = first[x]
        kids = [found.pop(f + j) for j in range(len(actions[x]))]
        probs = probabilities[x]
        if probs is None:
            found[x] = _frontier([o for k in kids for o in k])
            continue
        live = [(p, k) for p, k in zip(probs, kids) if p > 0]
        size = math.prod(len(k) for _, k in live)
        if size > MAX_OUTCOMES:
            raise InvalidGameError(
                f"Pareto optimality on this tree: the chance node at {arrays.history[x] or '(root)'} combines "
                f"{size:,} outcomes of its children (more than {MAX_OUTCOMES:,})"
            )
        combos = [(tuple(sum(p * v[i] for (p, _), (v, _) in zip(live, combo)) for i in range(len(arrays.agents))), None)
                  for combo in itertools.product(*(k for _, k in live))]
        found[x] = _frontier(combos)
    return found[node]


def _tree_solution(name: str, arrays: TreeArrays, node: int) -> Solution:
    outcomes = pareto_outcomes(arrays, node)
    n = len(arrays.agents)
    best = max(range(len(outcomes)), key=lambda k: (sum(outcomes[k][0]), -k))
    values, leaf = outcomes[best]
    profile = ActionProfile(arrays.agents, arrays.history[leaf]) if leaf is not None and len(arrays.history[leaf]) == n else None
    ordered = [outcomes[best]] + outcomes[:best] + outcomes[best + 1:]
    alternatives = tuple(dict.fromkeys(ActionProfile(arrays.agents, arrays.history[e]) for _, e in ordered
                                       if e is not None and len(arrays.history[e]) == n))
    return Solution(name, profile, tuple(float(v) for v in values), alternatives)


class Pareto(Singleton):
    """Every Pareto-optimal profile in ``alternatives``. Several are usual; ``profile`` is the
    one with the largest sum of utilities (the utilitarian choice among them), ties broken by
    the order of the cells (a normal form) or of the terminal nodes (a tree). On a tree the
    profiles are plan profiles and their outcomes are compared (module docstring); an outcome
    that is a lottery has no single action profile: if it is the utilitarian choice,
    ``profile`` is None, and it is not listed in ``alternatives``."""

    name = "pareto"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        if isinstance(game, GameTree):
            arrays = game.arrays
            node = subgame_node(arrays, given)
            return memoised(arrays, self, node, lambda: _tree_solution(self.name, arrays, node))
        nf = as_normal_form(game, given)
        cells = pareto_cells(nf)
        best = max(range(len(cells)), key=lambda k: (float(nf.payoffs[cells[k]].sum()), -k))
        cells.insert(0, cells.pop(best))
        return solution_from_cells(self.name, nf, cells)

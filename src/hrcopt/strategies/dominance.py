"""Dominance (Sec. 2.2): iterated elimination of strictly dominated actions.

* On a normal-form game (:func:`eliminate_dominated`): a pure strategy of agent i is strictly
  dominated when another of its strategies gives i a strictly higher utility against every
  remaining combination of the others' strategies. Rounds of elimination go on until nothing
  is dominated. Strict elimination never removes a pure Nash equilibrium.
* On a perfect-information tree (:func:`tree_survivors`), on the tree's structure: at a choice
  node of agent i, action a is strictly dominated by action b when whatever happens after
  b gives i more than whatever happens after a, i.e. the worst utility i can get after b
  exceeds the best it can get after a (over the outcomes the surviving actions below still
  allow; a chance node's outcomes are expectations, its worst and best the weighted sums of
  its children's). Subgames are independent in a perfect-information game, so eliminating
  from the leaves up reaches the fixed point in one pass. This is the elimination of
  conditionally dominated strategies (Shimoji and Watson 1998) in its strict form; no plan
  profile is listed (the tree of two humans and a robot has 1.6 million of them).

Every subgame-perfect equilibrium survives either elimination on a tree: at every node the
equilibrium action's value lies between the worst and the best it allows, and no other action
is worth more (tested). In a one-agent decision (the robot reacting to an observed human
action) the survivors are exactly the actions of maximal utility, which is the "max" of Eq. 8.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hrcopt.core.memo import Singleton
from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree, TreeArrays
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, memoised, solution_from_cells, subgame_node

#: Pairwise strategy comparisons per round (strategies squared times the others' combinations)
#: above which the normal-form elimination is refused.
MAX_COMPARISONS = 200_000_000
TOL = 1e-12


def eliminate_dominated(game: NormalFormGame) -> list[list[int]]:
    """The strategies (indices into the original game) of each agent that survive iterated
    elimination of strictly dominated strategies. Refused (InvalidGameError naming the size)
    above :data:`MAX_COMPARISONS` comparisons in a round."""
    keep = [list(range(n)) for n in game.shape]
    cells = int(np.prod(game.shape))
    for i, n in enumerate(game.shape):
        work = n * cells
        if work > MAX_COMPARISONS:
            raise InvalidGameError(
                f"eliminating the dominated strategies of {game.agents[i]!r} ({n:,} of them) compares {work:,} utilities "
                f"per round (more than {MAX_COMPARISONS:,}); on a tree, use the 'dominance' strategy on the tree itself"
            )
    changed = True
    while changed:
        changed = False
        for i in range(len(game.agents)):
            sub = game.payoffs[np.ix_(*keep, [i])][..., 0]
            u = np.moveaxis(sub, i, 0).reshape(len(keep[i]), -1)
            # a is dominated when some b beats it everywhere: compare each a with every b at once
            dominated = [a for a in range(len(keep[i])) if np.any(np.all(u > u[a], axis=1))]
            if dominated:
                keep[i] = [s for k, s in enumerate(keep[i]) if k not in set(dominated)]
                changed = True
    return keep


def tree_survivors(arrays: TreeArrays, node: int = 0) -> tuple[dict[int, tuple[int, ...]], list[tuple[float, ...]],
                                                                   list[tuple[float, ...]]]:
    """Elimination on the tree's structure in the subgame at ``node`` (module docstring):
    the surviving slots at every choice node, and per node the worst and the best utility of
    every agent over the outcomes that remain."""
    agent, first, actions, probabilities, utilities = arrays.agent, arrays.first, arrays.actions, arrays.probabilities, arrays.utilities
    k = len(arrays.agents)
    low: list = [None] * arrays.n_nodes
    high: list = [None] * arrays.n_nodes
    survivors: dict[int, tuple[int, ...]] = {}
    for x in reversed(arrays.subtree(node)):
        a = agent[x]
        if a < 0:
            low[x] = high[x] = utilities[x]
            continue
        f = first[x]
        m = len(actions[x])
        probs = probabilities[x]
        if probs is not None:
            low[x] = tuple(sum(p * low[f + j][i] for j, p in enumerate(probs)) for i in range(k))
            high[x] = tuple(sum(p * high[f + j][i] for j, p in enumerate(probs)) for i in range(k))
            continue
        best_worst = max(low[f + j][a] for j in range(m))
        kept = tuple(j for j in range(m) if high[f + j][a] >= best_worst - TOL)
        survivors[x] = kept
        low[x] = tuple(min(low[f + j][i] for j in kept) for i in range(k))
        high[x] = tuple(max(high[f + j][i] for j in kept) for i in range(k))
    return survivors, low, high


def _tree_solution(name: str, arrays: TreeArrays, node: int) -> Solution:
    survivors, _, _ = tree_survivors(arrays, node)
    n = len(arrays.agents)
    leaves: list[int] = []
    stack = [node]
    while stack:  # every terminal history along surviving actions, in the tree's order
        x = stack.pop()
        if arrays.agent[x] < 0:
            if len(arrays.history[x]) == n:
                leaves.append(x)
            continue
        if arrays.probabilities[x] is not None:
            continue  # a lottery: no single action profile
        stack.extend(arrays.first[x] + j for j in reversed(survivors[x]))
    if not leaves:  # every surviving outcome goes through a chance node: the first survivors' lottery
        return Solution(name, None, _first_survivors_value(arrays, node, survivors), ())
    profiles = tuple(ActionProfile(arrays.agents, arrays.history[x]) for x in leaves)
    return Solution(name, profiles[0], tuple(float(u) for u in arrays.utilities[leaves[0]]), profiles)


def _first_survivors_value(arrays: TreeArrays, node: int, survivors: dict[int, tuple[int, ...]]) -> tuple[float, ...]:
    """The utilities when every agent takes its first surviving action (expectations at chance nodes)."""
    x = node
    if arrays.agent[x] < 0:
        return tuple(float(u) for u in arrays.utilities[x])
    f = arrays.first[x]
    probs = arrays.probabilities[x]
    if probs is None:
        return _first_survivors_value(arrays, f + survivors[x][0], survivors)
    kids = [_first_survivors_value(arrays, f + j, survivors) for j in range(len(probs))]
    return tuple(sum(p * v[i] for p, v in zip(probs, kids)) for i in range(len(arrays.agents)))


class Dominance(Singleton):
    """The profiles left after iterated strict elimination. ``alternatives`` lists every
    surviving profile (on a normal form the product of the surviving strategies; on a tree
    every terminal history along surviving actions, in the tree's order); ``profile`` is the
    first of them, ``utilities`` its utilities."""

    name = "dominance"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        if isinstance(game, GameTree):
            arrays = game.arrays
            node = subgame_node(arrays, given)
            return memoised(arrays, self, node, lambda: _tree_solution(self.name, arrays, node))
        nf = as_normal_form(game, given)
        keep = eliminate_dominated(nf)
        reduced = nf.restrict(keep)
        cells = [tuple(keep[i][c] for i, c in enumerate(cell)) for cell in reduced.profiles()]
        return solution_from_cells(self.name, nf, cells)

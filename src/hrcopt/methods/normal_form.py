"""Normal (matrix) form: every agent picks a pure strategy at once (Sec. 2.1, Conitzer and
Sandholm 2006). Used for simultaneous moves (the gutter example of Sec. 3) and as the common
ground on which the dominance, Pareto and Stackelberg strategies work. A perfect-information
tree is turned into its *induced* normal form, whose pure strategies are plans: one action at
each of the agent's decision nodes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrcopt.core.memo import Singleton
from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree, History, TreeArrays

MAX_CELLS = 2_000_000

Plan = tuple[tuple[History, str], ...]


@dataclass(frozen=True)
class NormalFormGame:
    """``payoffs[s_1, ..., s_n, i]`` is agent i's utility when each agent j plays its pure
    strategy ``strategies[j][s_j]``. ``outcome`` maps a pure-strategy profile (indices) to
    the action profile that is played (for a plain matrix game the strategies are actions)."""

    agents: tuple[str, ...]
    strategies: tuple[tuple[object, ...], ...]
    payoffs: np.ndarray
    outcome: Callable[[tuple[int, ...]], ActionProfile | None] | None = None

    def __post_init__(self) -> None:
        shape = tuple(len(s) for s in self.strategies) + (len(self.agents),)
        if any(len(s) == 0 for s in self.strategies):
            raise InvalidGameError("every agent needs at least one strategy")
        if self.payoffs.shape != shape:
            raise InvalidGameError(f"payoff array has shape {self.payoffs.shape}, expected {shape}")
        if not np.all(np.isfinite(self.payoffs)):
            raise InvalidGameError("payoffs must be finite numbers")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.payoffs.shape[:-1]

    def profiles(self) -> itertools.product:
        return itertools.product(*(range(n) for n in self.shape))

    def action_profile(self, cell: tuple[int, ...]) -> ActionProfile | None:
        if self.outcome is not None:
            return self.outcome(cell)
        return ActionProfile(self.agents, tuple(str(self.strategies[i][s]) for i, s in enumerate(cell)))

    def restrict(self, keep: list[list[int]]) -> NormalFormGame:
        """The game where agent i may only use its strategies ``keep[i]`` (original order kept)."""
        payoffs = self.payoffs[np.ix_(*keep, range(len(self.agents)))]
        strategies = tuple(tuple(self.strategies[i][k] for k in ks) for i, ks in enumerate(keep))
        if self.outcome is None:
            return NormalFormGame(self.agents, strategies, payoffs)
        parent = self.outcome
        return NormalFormGame(
            self.agents, strategies, payoffs, lambda cell: parent(tuple(keep[i][c] for i, c in enumerate(cell)))
        )


class NormalForm(Singleton):
    """Method M = normal form: the iteration's utility profile as an n-dimensional payoff array
    (whatever the order: a sequential iteration is seen as if the agents chose at once)."""

    name = "normal-form"
    plans_ahead = False

    def build(self, iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> NormalFormGame:
        """The payoff array of the iteration under ``metrics`` (Eq. 7)."""
        return self.matrix(utility.utility_profile(iteration, metrics))

    def matrix(self, utilities: UtilityProfile) -> NormalFormGame:
        """The payoff array of a utility profile."""
        sets = utilities.action_sets
        payoffs = np.empty(tuple(len(s) for s in sets) + (len(sets),))
        for cell in itertools.product(*(range(len(s)) for s in sets)):
            payoffs[cell] = utilities[tuple(sets[i][c] for i, c in enumerate(cell))]
        return NormalFormGame(utilities.agents, sets, payoffs)


def _choice_nodes(arrays: TreeArrays, agent: int) -> list[int]:
    """The agent's choice nodes in depth-first order (the order of its plans' digits)."""
    return [n for n in arrays.subtree(0) if arrays.agent[n] == agent and arrays.probabilities[n] is None]


def induced_normal_form(tree: GameTree) -> NormalFormGame:
    """The induced normal form of a PIEF tree: agent i's pure strategies are its plans (an
    action at every one of its choice nodes, the first node's action varying slowest); chance
    nodes are replaced by expectations. The payoffs of every plan profile are computed at
    once: every cell walks the tree (a chance node splits it into weighted branches), so the
    cost is the number of cells times the depth. A tree whose induced form has more than
    :data:`MAX_CELLS` cells is refused, with the number of cells it would need."""
    arrays = tree.arrays
    n = len(tree.agents)
    nodes = [_choice_nodes(arrays, i) for i in range(n)]
    sizes = [[len(arrays.actions[x]) for x in nodes[i]] for i in range(n)]
    shape = tuple(math.prod(m) for m in sizes)
    cells = math.prod(shape)
    if cells > MAX_CELLS:
        raise InvalidGameError(
            f"the induced normal form of this tree has {cells:,} cells (plans per agent: "
            f"{' x '.join(f'{p:,}' for p in shape)}; more than {MAX_CELLS:,}); "
            "use a strategy that works on the tree ('spe', 'pareto', 'dominance')"
        )
    plans: list[list[Plan]] = []
    for i in range(n):
        combos = itertools.product(*(arrays.actions[x] for x in nodes[i]))
        plans.append([tuple((arrays.history[x], a) for x, a in zip(nodes[i], combo)) for combo in combos])
    # digit of node x in its agent's plan index: (s // stride[x]) % width[x]
    n_nodes = arrays.n_nodes
    stride = np.ones(n_nodes, dtype=np.int64)
    width = np.ones(n_nodes, dtype=np.int64)
    for i in range(n):
        acc = 1
        for x, m in zip(reversed(nodes[i]), reversed(sizes[i])):
            stride[x], width[x] = acc, m
            acc *= m
    agent = np.asarray(arrays.agent, dtype=np.int64)
    first = np.asarray(arrays.first, dtype=np.int64)
    chance = np.array([p is not None for p in arrays.probabilities])
    strategy = np.stack(np.unravel_index(np.arange(cells), shape)) if n else np.zeros((0, 1), dtype=np.int64)
    cell = np.arange(cells)
    pos = np.zeros(cells, dtype=np.int64)
    weight = np.ones(cells)
    payoffs = np.zeros((cells, n))
    utilities = np.array([u if u is not None else (0.0,) * n for u in arrays.utilities], dtype=float).reshape(n_nodes, n)
    while pos.size:
        leaf = agent[pos] < 0
        if leaf.any():
            np.add.at(payoffs, cell[leaf], weight[leaf, None] * utilities[pos[leaf]])
            keep = ~leaf
            cell, pos, weight = cell[keep], pos[keep], weight[keep]
        at_chance = chance[pos]
        if at_chance.any():
            split_cells, split_pos, split_weight = [], [], []
            for x in np.unique(pos[at_chance]):
                here = pos == x
                f = first[x]
                for k, p in enumerate(arrays.probabilities[x]):
                    if p > 0:
                        split_cells.append(cell[here])
                        split_pos.append(np.full(int(here.sum()), f + k, dtype=np.int64))
                        split_weight.append(weight[here] * p)
            keep = ~at_chance
            cell = np.concatenate([cell[keep], *split_cells])
            pos = np.concatenate([pos[keep], *split_pos])
            weight = np.concatenate([weight[keep], *split_weight])
            continue
        digit = (strategy[agent[pos], cell] // stride[pos]) % width[pos]
        pos = first[pos] + digit
    lookup = [[dict(p) for p in plans[i]] for i in range(n)]

    def outcome(c: tuple[int, ...]) -> ActionProfile | None:
        x = 0
        while arrays.agent[x] >= 0:
            if arrays.probabilities[x] is not None:
                return None
            x = arrays.child(x, lookup[arrays.agent[x]][c[arrays.agent[x]]][arrays.history[x]])
        history = arrays.history[x]
        return ActionProfile(tree.agents, history) if len(history) == n else None

    return NormalFormGame(tree.agents, tuple(tuple(p) for p in plans), payoffs.reshape(shape + (n,)), outcome)

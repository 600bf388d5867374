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

from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.core.utility import Iteration, MetricSet, UtilityFunction
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import Decision, GameTree, History, Node, Terminal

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


class NormalForm:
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


def _choice_nodes(node: Node, agent: int) -> list[Decision]:
    if isinstance(node, Terminal):
        return []
    here = [node] if (node.agent == agent and not node.is_chance) else []
    return here + [d for child in node.children for d in _choice_nodes(child, agent)]


def induced_normal_form(tree: GameTree) -> NormalFormGame:
    """The induced normal form of a PIEF tree: agent i's pure strategies are its plans (an
    action at every one of its choice nodes); chance nodes are replaced by expectations."""
    n = len(tree.agents)
    nodes = [_choice_nodes(tree.root, i) for i in range(n)]
    plans: list[list[Plan]] = []
    for i in range(n):
        combos = itertools.product(*(d.actions for d in nodes[i]))
        plans.append([tuple((d.history, a) for d, a in zip(nodes[i], combo)) for combo in combos])
    cells = math.prod(len(p) for p in plans)
    if cells > MAX_CELLS:
        raise InvalidGameError(
            f"the induced normal form of this tree has {cells} cells (more than {MAX_CELLS}); "
            "use the subgame-perfect strategy ('spe'), which works on the tree directly"
        )
    lookup = [[dict(p) for p in plans[i]] for i in range(n)]

    def value(node: Node, cell: tuple[int, ...]) -> np.ndarray:
        if isinstance(node, Terminal):
            return np.asarray(node.utilities, dtype=float)
        if node.is_chance:
            assert node.probabilities is not None
            return sum((p * value(c, cell) for p, c in zip(node.probabilities, node.children) if p > 0), np.zeros(n))
        return value(node.child(lookup[node.agent][cell[node.agent]][node.history]), cell)

    def outcome(cell: tuple[int, ...]) -> ActionProfile | None:
        node = tree.root
        while isinstance(node, Decision):
            if node.is_chance:
                return None
            node = node.child(lookup[node.agent][cell[node.agent]][node.history])
        return ActionProfile(tree.agents, node.history)

    shape = tuple(len(p) for p in plans)
    payoffs = np.empty(shape + (n,))
    for cell in itertools.product(*(range(k) for k in shape)):
        payoffs[cell] = value(tree.root, cell)
    return NormalFormGame(tree.agents, tuple(tuple(p) for p in plans), payoffs, outcome)

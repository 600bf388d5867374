"""Nash equilibrium (Sec. 4.2).

* :func:`best_response` is Eq. 9: A_i* in BR(A_-i) iff U(A_i*|A_-i) >= U(A_i|A_-i) for all A_i.
* :class:`PureNash` finds every pure-strategy Nash equilibrium of a game: profiles where every
  agent best-responds to the others. On a tree it works on the induced normal form.
* :class:`SubgamePerfect` is the subgame-perfect Nash equilibrium (SPNE) of a PIEF tree by
  backward induction: at every node the agent picks the action with the highest utility,
  knowing what follows (the robot "chooses the action with the highest utility knowing the one
  chosen by the human", Sec. 5.1.5); chance nodes take the expectation.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hrcopt.core.profiles import ActionProfile
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import Decision, GameTree, History, Node, Terminal
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import Solution, as_normal_form, best_response_mask, solution_from_cells, subgame

TOL = 1e-12


def best_response(utilities: Mapping[str, float]) -> tuple[str, ...]:
    """Eq. 9 for one agent whose opponents' actions are fixed: every action whose utility is
    maximal, in the given order (so ``best_response(u)[0]`` breaks ties by action order)."""
    if not utilities:
        raise InvalidGameError("best response of an agent with no action")
    top = max(utilities.values())
    return tuple(a for a, u in utilities.items() if u >= top - TOL)


def pure_nash_cells(game: NormalFormGame) -> list[tuple[int, ...]]:
    """Every cell of the game where each agent best-responds (pure Nash equilibria)."""
    mask = np.ones(game.shape, dtype=bool)
    for i in range(len(game.agents)):
        mask &= best_response_mask(game, i)
    return [tuple(int(x) for x in c) for c in np.argwhere(mask)]


class PureNash:
    """Every pure Nash equilibrium. ``profile`` is the first in the strategies' order
    (lexicographic over agents); ``alternatives`` lists all. A game with no pure equilibrium
    raises InvalidGameError (use the mixed equilibria of the normal-form method)."""

    name = "nash"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        if isinstance(game, GameTree):
            # On a perfect-information tree the paper's Nash equilibrium is the subgame-perfect one.
            return SubgamePerfect().solve(game, given)
        nf = as_normal_form(game, given)
        return solution_from_cells(self.name, nf, pure_nash_cells(nf))


Outcome = tuple[tuple[float, ...], tuple[str, ...]]


class SubgamePerfect:
    """SPNE by backward induction over the whole tree (Sec. 4.2).

    Ties: the chosen plan takes, at every node, the first maximising action in chi's order;
    ``alternatives`` lists the outcome of every subgame-perfect equilibrium (all ways of
    breaking ties), computed exactly; ``plan`` gives the chosen action at every choice node.
    With ``given`` actions (observed moves), the subgame they lead to is solved."""

    name = "spe"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        if not isinstance(game, GameTree):
            raise InvalidGameError("the subgame-perfect strategy needs a game tree (method 'pief')")
        prefix, sub = subgame(game, given)
        plan: dict[History, str] = {}
        values = self._induce(sub.root, plan)
        path = self._path(sub.root, plan)
        profile = ActionProfile(game.agents, prefix + path) if path is not None else None
        outcomes = self._outcomes(sub.root)
        alternatives = tuple(
            dict.fromkeys(ActionProfile(game.agents, prefix + p) for _, p in outcomes if len(prefix + p) == len(game.agents))
        )
        return Solution(self.name, profile, tuple(float(v) for v in values), alternatives, plan)

    def _induce(self, node: Node, plan: dict[History, str]) -> np.ndarray:
        if isinstance(node, Terminal):
            return np.asarray(node.utilities, dtype=float)
        child_values = [self._induce(c, plan) for c in node.children]
        if node.is_chance:
            assert node.probabilities is not None
            return sum((p * v for p, v in zip(node.probabilities, child_values)), np.zeros_like(child_values[0]))
        own = {a: float(v[node.agent]) for a, v in zip(node.actions, child_values)}
        choice = best_response(own)[0]
        plan[node.history] = choice
        return child_values[node.actions.index(choice)]

    def _path(self, node: Node, plan: dict[History, str]) -> tuple[str, ...] | None:
        path: list[str] = []
        while isinstance(node, Decision):
            if node.is_chance:
                return None
            action = plan[node.history]
            path.append(action)
            node = node.child(action)
        return tuple(path)

    def _outcomes(self, node: Node) -> list[Outcome]:
        """All SPE outcomes (utilities, path) of the subgame at ``node``. An outcome v of child c
        is an equilibrium outcome iff v_i >= max over other children c' of the worst equilibrium
        value of agent i in c' (the other subgames can be resolved against i)."""
        if isinstance(node, Terminal):
            return [(tuple(node.utilities), ())]
        per_child = [self._outcomes(c) for c in node.children]
        if node.is_chance:
            assert node.probabilities is not None
            # A lottery: keep the outcome under the first equilibrium of each child (path stops here).
            value = sum(
                (p * np.asarray(o[0][0]) for p, o in zip(node.probabilities, per_child)), np.zeros(len(per_child[0][0][0]))
            )
            return [(tuple(float(x) for x in value), ())]
        i = node.agent
        worst = [min(v[i] for v, _ in outs) for outs in per_child]
        result: list[Outcome] = []
        for k, (action, outs) in enumerate(zip(node.actions, per_child)):
            rivals = max((w for j, w in enumerate(worst) if j != k), default=-np.inf)
            result.extend((v, (action,) + p) for v, p in outs if v[i] >= rivals - TOL)
        return result

"""What every decision-making strategy S shares: the :class:`Solution` it returns, the
``given`` actions (actions already observed, such as the human's move the robot reacts to)
and the way a game is narrowed to them.

A strategy follows :class:`hrcopt.core.decision.Strategy`: a ``name`` and ``solve(game,
given) -> Solution`` where ``game`` is a :class:`~hrcopt.methods.extensive.GameTree` or a
:class:`~hrcopt.methods.normal_form.NormalFormGame`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping

import numpy as np

from hrcopt.core.decision import Solution
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import GameTree, History, TreeArrays
from hrcopt.methods.normal_form import NormalFormGame, induced_normal_form


def subgame_node(arrays: TreeArrays, given: Mapping[str, str] | None) -> int:
    """Follow the ``given`` actions from the root of a tree in array form; return the node of
    the first agent whose action is not given (Sec. 4.2: a subgame of T rooted at H is the
    restriction of T to the descendants of H)."""
    node = 0
    if not given:
        return node
    agents = arrays.agents
    for name in given:
        if name not in agents:
            raise InvalidGameError(f"given action for unknown agent {name!r}; agents are {', '.join(agents)}")
    left = dict(given)
    agent = arrays.agent
    while agent[node] >= 0 and agents[agent[node]] in left:
        node = arrays.child(node, left.pop(agents[agent[node]]))
    if left:
        raise InvalidGameError(
            f"given actions {left} are not on the path from the root: in a sequential game only the "
            "actions of agents who act first can be observed"
        )
    return node


def subgame(tree: GameTree, given: Mapping[str, str] | None) -> tuple[History, GameTree]:
    """The history walked by the ``given`` actions and the subgame they lead to, as a tree
    (see :func:`subgame_node`)."""
    node = subgame_node(tree.arrays, given)
    if node == 0:
        return (), tree
    history = tree.arrays.history[node]
    return history, GameTree(tree.agents, tree.node(history))


def memoised(arrays: TreeArrays, strategy: Hashable, node: int, solve: Callable[[], Solution]) -> Solution:
    """The solution of ``strategy`` for the subgame at ``node``, stored on the tree (solving
    once). The key is the strategy itself, not its name: two strategies of one name with other
    parameters (a frozen dataclass each) keep their own answers; a strategy should be a value
    (hashable and equal by its parameters, e.g. a frozen dataclass), or it is keyed by its
    identity and never changed."""
    key = (strategy, node)
    found = arrays.memo.get(key)
    if found is None:
        found = arrays.memo[key] = solve()
    return found


def as_normal_form(game: GameTree | NormalFormGame, given: Mapping[str, str] | None) -> NormalFormGame:
    """A normal-form view of ``game`` with the ``given`` agents held to their observed action."""
    if isinstance(game, GameTree):
        _, sub = subgame(game, given)
        return induced_normal_form(sub)
    keep = [list(range(n)) for n in game.shape]
    for name, action in (given or {}).items():
        if name not in game.agents:
            raise InvalidGameError(f"given action for unknown agent {name!r}; agents are {', '.join(game.agents)}")
        i = game.agents.index(name)
        labels = [str(s) for s in game.strategies[i]]
        if action not in labels:
            raise InvalidGameError(f"{name!r} has no strategy {action!r}; expected one of {', '.join(labels)}")
        keep[i] = [labels.index(action)]
    return game.restrict(keep)


def solution_from_cells(name: str, game: NormalFormGame, cells: list[tuple[int, ...]]) -> Solution:
    """A Solution whose optimal profiles are the outcomes of the given pure-strategy cells."""
    if not cells:
        raise InvalidGameError(f"strategy {name!r} found no optimal profile in this game")
    profiles = [game.action_profile(c) for c in cells]
    unique = tuple(dict.fromkeys(p for p in profiles if p is not None))
    return Solution(name, profiles[0], tuple(float(u) for u in game.payoffs[cells[0]]), unique)


def best_response_mask(game: NormalFormGame, agent: int) -> np.ndarray:
    """Boolean array over cells: True where agent's strategy is a best response (Eq. 9) to the
    others' strategies in that cell (ties: every maximiser is a best response)."""
    u = game.payoffs[..., agent]
    return u >= u.max(axis=agent, keepdims=True) - 1e-12

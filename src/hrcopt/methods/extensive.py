"""Perfect-information extensive form (PIEF, Sec. 4.1).

A game in PIEF is the tuple T = ({N}, {A}, {H}, {Z}, chi, rho, sigma, {U}): the agents, the
actions, the non-terminal choice nodes H, the terminal nodes Z, the action function chi
(the actions available at a node), the agent function rho (who acts at a node), the successor
function sigma (node x action -> node) and the utilities at the terminal nodes. This module
builds that tree for one iteration in which any number of agents act in sequence (Figure 4):
each agent's node has one arrow per feasible action; an agent whose behaviour is given as
probabilities (a stochastic human, Sec. 5.4.1) gets a chance node instead of a choice node.
A node is identified by its history, the tuple of actions taken from the root.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.memo import BoundedCache, Singleton
from hrcopt.core.profiles import UtilityProfile
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, UtilityFunction, UtilityTable
from hrcopt.errors import InvalidGameError, UnknownActionError

History = tuple[str, ...]


@dataclass(frozen=True)
class Terminal:
    """A terminal node z in Z: the utility of every agent for the branch ``history``."""

    history: History
    utilities: tuple[float, ...]


@dataclass(frozen=True)
class Decision:
    """A non-terminal node h in H: agent rho(h) chooses among chi(h); ``probabilities`` is set
    for a chance node (a stochastic agent), None for a choice node."""

    history: History
    agent: int
    actions: tuple[str, ...]
    children: tuple[Decision | Terminal, ...]
    probabilities: tuple[float, ...] | None = None

    @property
    def is_chance(self) -> bool:
        return self.probabilities is not None

    def child(self, action: str) -> Decision | Terminal:
        """sigma(h, a)."""
        try:
            return self.children[self.actions.index(action)]
        except ValueError:
            raise UnknownActionError(
                f"action {action!r} is not available at node {self.history or '(root)'}; expected one of {', '.join(self.actions)}"
            ) from None


Node = Decision | Terminal


class TreeArrays:
    """The array form of a PIEF tree: nodes numbered in level order (the root 0, then its
    children, then theirs: a parent comes before its children and siblings are contiguous), one
    entry per node in each tuple:

    * ``agent[n]``: rho(n), the index of the acting agent, -1 at a terminal node;
    * ``first[n]``: sigma(n, chi(n)[k]) = ``first[n] + k``;
    * ``actions[n]``: chi(n), () at a terminal node;
    * ``probabilities[n]``: the chance node's probabilities, None at a choice or terminal node;
    * ``utilities[n]``: the terminal node's utility of every agent, None elsewhere;
    * ``history[n]``: the actions from the root (the readable tree's name of the node).

    This is what the strategies solve (no node objects on the hot path); the readable tree
    (:class:`Decision`, :class:`Terminal`) is built from it on demand, and the other way round.
    A tree's solutions are memoised on its array form (``memo``): the tree is immutable."""

    __slots__ = ("agents", "agent", "first", "actions", "_probabilities", "_utilities", "history", "memo", "product")

    def __init__(self, agents: tuple[str, ...], agent: tuple[int, ...], first: tuple[int, ...],
                 actions: tuple[tuple[str, ...], ...], probabilities: tuple[tuple[float, ...] | None, ...] | None,
                 utilities: tuple[tuple[float, ...] | None, ...] | None, history: tuple[History, ...],
                 product: ProductForm | None = None) -> None:
        if (probabilities is None or utilities is None) and product is None:
            raise InvalidGameError("a tree in array form needs its probabilities and utilities, or its product form")
        self.agents = agents
        self.agent = agent
        self.first = first
        self.actions = actions
        self._probabilities = probabilities
        self._utilities = utilities
        self.history = history
        self.memo: dict = {}
        self.product = product

    @property
    def probabilities(self) -> tuple[tuple[float, ...] | None, ...]:
        """Per node: the chance node's probabilities, None elsewhere (of a tree in product form:
        made when first asked)."""
        found = self._probabilities
        if found is None:
            form = self.product
            rows: list = [None] * len(self.agent)
            for level, row in zip(form.levels, form.chance):  # type: ignore[union-attr]
                if row is not None:
                    rows[level.start: level.stop] = [row] * len(level)
            found = self._probabilities = tuple(rows)
        return found

    @property
    def utilities(self) -> tuple[tuple[float, ...] | None, ...]:
        """Per node: the terminal node's utility of every agent, None elsewhere (of a tree in
        product form: made when first asked)."""
        found = self._utilities
        if found is None:
            form = self.product
            rows: list[tuple[float, ...] | None] = [None] * form.levels[-1].start  # type: ignore[union-attr]
            rows.extend(form.rows)  # type: ignore[union-attr]
            found = self._utilities = tuple(rows)
        return found

    @property
    def n_nodes(self) -> int:
        return len(self.agent)

    def child(self, node: int, action: str) -> int:
        """sigma(node, action), as a node number."""
        try:
            return self.first[node] + self.actions[node].index(action)
        except ValueError:
            raise UnknownActionError(
                f"action {action!r} is not available at node {self.history[node] or '(root)'}; "
                f"expected one of {', '.join(self.actions[node])}"
            ) from None

    def subtree(self, node: int) -> list[int]:
        """The nodes of the subgame rooted at ``node``, in depth-first order."""
        out = []
        stack = [node]
        agent, first, actions = self.agent, self.first, self.actions
        while stack:
            n = stack.pop()
            out.append(n)
            if agent[n] >= 0:
                f = first[n]
                stack.extend(range(f + len(actions[n]) - 1, f - 1, -1))
        return out

    @classmethod
    def from_root(cls, agents: tuple[str, ...], root: Node) -> TreeArrays:
        """The array form of a readable tree."""
        agent, first, actions, probabilities, utilities, history = [], [], [], [], [], []
        level: list[Node] = [root]
        while level:
            following: list[Node] = []
            offset = len(agent) + len(level)
            for node in level:
                history.append(node.history)
                if isinstance(node, Terminal):
                    agent.append(-1)
                    first.append(-1)
                    actions.append(())
                    probabilities.append(None)
                    utilities.append(tuple(float(u) for u in node.utilities))
                    continue
                agent.append(node.agent)
                first.append(offset + len(following))
                actions.append(node.actions)
                probabilities.append(tuple(float(p) for p in node.probabilities) if node.probabilities is not None else None)
                utilities.append(None)
                following.extend(node.children)
            level = following
        return cls(tuple(agents), tuple(agent), tuple(first), tuple(actions), tuple(probabilities), tuple(utilities), tuple(history))

    def root_node(self) -> Node:
        """The readable tree (Decision and Terminal objects)."""
        built: list[Node | None] = [None] * self.n_nodes
        for n in range(self.n_nodes - 1, -1, -1):
            if self.agent[n] < 0:
                built[n] = Terminal(self.history[n], self.utilities[n])  # type: ignore[arg-type]
            else:
                f = self.first[n]
                children = tuple(built[f + k] for k in range(len(self.actions[n])))
                built[n] = Decision(self.history[n], self.agent[n], self.actions[n], children, self.probabilities[n])  # type: ignore[arg-type]
        return built[0]  # type: ignore[return-value]


class ProductForm:
    """The tree of an iteration in which agent j acts at depth j with the same actions whatever
    came before (the tree of every action profile, Figure 4) as arrays, one per depth:
    ``levels[j]`` the node numbers at depth j, ``sizes[j]`` the number of actions of agent j,
    ``chance[j]`` its probabilities (None for a choice), ``rows`` the utilities of the leaves,
    one tuple per leaf, left to right, and ``leaves`` the same as an array of shape (profiles,
    agents), made when first asked (what a large tree is solved with, a depth at a time).
    Node x at depth j with local index i = x - levels[j].start has children i * sizes[j] + a
    at depth j + 1."""

    __slots__ = ("levels", "sizes", "chance", "rows", "_leaves")

    def __init__(self, levels: tuple[range, ...], sizes: tuple[int, ...], chance: tuple[Any, ...],
                 rows: tuple[tuple[float, ...], ...]) -> None:
        self.levels = levels
        self.sizes = sizes
        self.chance = chance
        self.rows = rows
        self._leaves: np.ndarray | None = None

    @property
    def leaves(self) -> np.ndarray:
        found = self._leaves
        if found is None:
            found = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.sizes))
            found.flags.writeable = False
            self._leaves = found
        return found


@dataclass(frozen=True, eq=False)
class _Shape:
    """The level-order numbering of an iteration's tree (agents acting in sequence, each with
    its own actions whatever came before: the tree of every action profile)."""

    agent: tuple[int, ...]
    first: tuple[int, ...]
    actions: tuple[tuple[str, ...], ...]
    history: tuple[History, ...]
    levels: tuple[range, ...]


_SHAPES = BoundedCache(1024)


def _shape(action_sets: tuple[tuple[str, ...], ...]) -> _Shape:
    found = _SHAPES.get(action_sets)
    if found is not None:
        return found
    agent: list[int] = []
    first: list[int] = []
    actions: list[tuple[str, ...]] = []
    history: list[History] = [()]
    levels = []
    level: list[History] = [()]
    for depth, names in enumerate(action_sets):
        start = len(agent)
        offset = start + len(level)
        m = len(names)
        agent.extend([depth] * len(level))
        first.extend(range(offset, offset + m * len(level), m))
        actions.extend([names] * len(level))
        singles = [(a,) for a in names]
        following: list[History] = []
        for h in level:
            following.extend(map(h.__add__, singles))  # h + (a,) for each action, in C
        levels.append(range(start, start + len(level)))
        history.extend(following)
        level = following
    levels.append(range(len(agent), len(agent) + len(level)))
    agent.extend([-1] * len(level))
    first.extend([-1] * len(level))
    actions.extend([()] * len(level))
    return _SHAPES.put(action_sets, _Shape(tuple(agent), tuple(first), tuple(actions), tuple(history), tuple(levels)))


def iteration_arrays(iteration: Iteration, utilities: tuple[tuple[float, ...], ...]) -> TreeArrays:
    """The array form of the iteration's tree (Figure 4) with ``utilities`` at the leaves, one
    row per action profile in the order of ``itertools.product`` (the leaves left to right:
    a :class:`~hrcopt.core.utility.UtilityTable`, or any rows of numbers); an agent with a
    behaviour gets chance nodes. Nothing is made per node: the tree's shape is shared by
    every iteration of the same actions, its probabilities and utilities are the product
    form's rows (:class:`TreeArrays` makes the per-node tuples when asked)."""
    sets = tuple([a.action_names for a in iteration.agents])
    shape = _shape(sets)
    leaves = shape.levels[-1]
    rows: tuple[tuple[float, ...], ...]
    if isinstance(utilities, UtilityTable):  # f_u's table: one row of the agents' utilities per profile
        rows = utilities
    else:
        rows = tuple(tuple(float(u) for u in row) for row in utilities)
        wrong = next((row for row in rows if len(row) != len(sets)), None)
        if wrong is not None:
            raise InvalidGameError(f"expected a utility for each of the {len(sets)} agents in every row, got {wrong!r}")
    if len(rows) != len(leaves):
        raise InvalidGameError(f"expected {len(leaves)} utility rows (one per action profile), got {len(rows)}")
    behaviour = iteration.behaviour
    chance = tuple([tuple([float(behaviour[agent.name].get(a, 0.0)) for a in names]) if behaviour.get(agent.name) else None
                    for agent, names in zip(iteration.agents, sets)]) if behaviour else (None,) * len(sets)
    product = ProductForm(shape.levels, tuple([len(a) for a in sets]), chance, rows)
    return TreeArrays(iteration.agent_names, shape.agent, shape.first, shape.actions, None, None, shape.history, product)


class GameTree:
    """The PIEF tree of an iteration: ``agents`` in order and the ``root`` node.

    Two forms of the same tree: the readable one (``root``: :class:`Decision` and
    :class:`Terminal` nodes, for drawing, export and teaching) and the array form
    (``arrays``: :class:`TreeArrays`, what the strategies solve). A tree is made from either
    (``GameTree(agents, root)`` or ``GameTree(agents, arrays=...)``); the other form is built
    the first time it is asked for."""

    def __init__(self, agents: tuple[str, ...], root: Node | None = None, *, arrays: TreeArrays | None = None) -> None:
        if (root is None) == (arrays is None):
            raise InvalidGameError("a game tree is made from its root node or from its array form (one of them)")
        self.agents = tuple(agents)
        self._root = root
        self._arrays = arrays

    @property
    def root(self) -> Node:
        if self._root is None:
            self._root = self._arrays.root_node()  # type: ignore[union-attr]
        return self._root

    @property
    def arrays(self) -> TreeArrays:
        if self._arrays is None:
            self._arrays = TreeArrays.from_root(self.agents, self._root)  # type: ignore[arg-type]
        return self._arrays

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GameTree) and self.agents == other.agents and self.root == other.root

    def __hash__(self) -> int:
        return hash((self.agents, self.root))

    def __repr__(self) -> str:
        return f"GameTree(agents={self.agents!r}, nodes={self.arrays.n_nodes})"

    def nodes(self) -> Iterator[Node]:
        stack: list[Node] = [self.root]
        while stack:
            node = stack.pop()
            yield node
            if isinstance(node, Decision):
                stack.extend(reversed(node.children))

    @property
    def H(self) -> tuple[Decision, ...]:
        """The non-terminal nodes {H} (choice and chance nodes)."""
        return tuple(n for n in self.nodes() if isinstance(n, Decision))

    @property
    def Z(self) -> tuple[Terminal, ...]:
        """The terminal nodes {Z}."""
        return tuple(n for n in self.nodes() if isinstance(n, Terminal))

    def node(self, history: History) -> Node:
        node = self.root
        for action in history:
            if not isinstance(node, Decision):
                raise InvalidGameError(f"history {history} goes past a terminal node")
            node = node.child(action)
        return node

    def chi(self, history: History) -> tuple[str, ...]:
        """The action function chi: the actions available at the node."""
        node = self.node(history)
        return node.actions if isinstance(node, Decision) else ()

    def rho(self, history: History) -> str:
        """The agent function rho: the agent who acts at the node."""
        node = self.node(history)
        if not isinstance(node, Decision):
            raise InvalidGameError(f"node {history} is terminal: no agent acts there")
        return self.agents[node.agent]

    def sigma(self, history: History, action: str) -> Node:
        """The successor function sigma: the node reached by ``action`` at ``history``."""
        node = self.node(history)
        if not isinstance(node, Decision):
            raise InvalidGameError(f"node {history} is terminal: it has no successor")
        return node.child(action)


#: Trees built so far, per utility table (its values), iteration structure and chance nodes: the iteration
#: is the same every turn (Sec. 5.1.2), so a robot builds its tree once.
TREES = BoundedCache(8192)


class ExtensiveForm(Singleton):
    """Method M = PIEF: the iteration's agents act in sequence, in the iteration's order; the
    leaves carry the utility profile f_u gives for the metric set (Eq. 7)."""

    name = "pief"
    plans_ahead = False

    def build(self, iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> GameTree:
        """The tree of the iteration with the utilities of ``metrics`` at its leaves (in array
        form). It is cached per utility table (itself cached per iteration and metric set),
        structure and chance nodes: iterations that differ only in what the utilities do not
        depend on (quantities no rule reads, a C3 robot's t_C1 and t_C2 once Eq. 14 has
        chosen, the time t when no rule reads it) share one tree; the iteration object
        remembers its tree (:meth:`Iteration.memo`)."""
        return iteration.memo(("tree", metrics, utility), lambda: self._shared_tree(iteration, metrics, utility))

    @staticmethod
    def _shared_tree(iteration: Iteration, metrics: MetricSet, utility: UtilityFunction) -> GameTree:
        _check_sequential(iteration)
        table = utility.utility_table(iteration, metrics)
        behaviour = iteration.behaviour
        key = (table, iteration.structure, tuple([(a, tuple(p.items())) for a, p in behaviour.items()]) if behaviour else ())
        found = TREES.get(key)
        if found is None:
            found = TREES.put(key, GameTree(iteration.agent_names, arrays=iteration_arrays(iteration, table)))
        return found

    def tree(self, iteration: Iteration, utilities: UtilityProfile) -> GameTree:
        """The tree of the iteration with the given utility profile at its leaves (Figure 4)."""
        _check_sequential(iteration)
        rows = [utilities[p] for p in itertools.product(*(a.action_names for a in iteration.agents))]
        return GameTree(iteration.agent_names, arrays=iteration_arrays(iteration, rows))


def _check_sequential(iteration: Iteration) -> None:
    if iteration.order != "sequential":
        raise InvalidGameError(
            "the perfect-information extensive form needs agents acting in sequence; "
            f"this iteration is {iteration.order!r} (use the 'normal-form' method)"
        )

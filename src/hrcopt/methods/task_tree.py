"""Whole-task game trees: the task protocol unrolled over d iterations, solved by backward
induction (Eq. 8 written as a tree).

From a state of a finite task (its array form, :class:`~hrcopt.methods.tabular.TaskTable`),
the tree plays d iterations: within each, the agents act in the task's order, a human as a
chance node (its behaviour model's probabilities), a robot as a choice node; where an iteration
ends the tree goes on with the next state's iteration, until the task is complete (a leaf worth
nothing more) or d iterations have been played (a leaf worth a terminal value of the state
reached: 0 for the cost of the d iterations alone, or an expected cost to complete, such as the
Bellman method's V, for the whole task). The cost of an iteration, ``sum_m eps_m M_m`` of its
moves (the stage cost of Eq. 8), is paid on the edge that ends it.

Backward induction gives every node its expected cost: a chance node the expectation over its
branches, a robot's node the minimum (the robot choosing, Eq. 8) or the branch a given policy
takes. With the terminal values of a policy's exact evaluation, the root's value under that
policy is the exact expected cost (the Bellman equation, unrolled); with the optimal V it is the
optimal cost, whatever d.

The tree is in array form, numbered level by level (a parent before its children, siblings
contiguous), built and solved a level at a time with numpy: no node objects. For the puzzle
with nothing forced or completed within 6 iterations (3 x 3 branches each) that is 797,161
nodes.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.methods.tabular import CHANCE, DECISION, LEAF, TaskTable

__all__ = ["MAX_NODES", "TaskTree", "TreeValues", "unroll"]

#: Trees larger than this are refused (about 30 bytes a node while building).
MAX_NODES = 50_000_000


class TreeValues:
    """Backward induction on a :class:`TaskTree`: ``values[x]`` the expected cost from node x
    (the iteration costs still to come plus the terminal value), ``choice[x]`` the slot the
    robot takes at a choice node (-1 elsewhere); both also level by level (``by_level``)."""

    def __init__(self, values: list[np.ndarray], choice: list[np.ndarray]) -> None:
        self.by_level = (tuple(values), tuple(choice))

    @property
    def value(self) -> float:
        """The expected cost from the root."""
        return float(self.by_level[0][0][0])

    @cached_property
    def values(self) -> np.ndarray:
        return np.concatenate(self.by_level[0])

    @cached_property
    def choice(self) -> np.ndarray:
        return np.concatenate(self.by_level[1])


#: The columns of a level: the table node (at a leaf: 0), kind, children count, slot in the
#: parent, the table leaf of the iteration ending on the edge into the node (-1: none), the state
#: the node is in (at a leaf: the state reached, ``table.done`` if complete) and the flat index of
#: its branch in the table's chance probabilities (parent's table node * width + slot).
COLUMNS = ("node", "kind", "count", "slot", "ends", "state", "edge")


class TaskTree:
    """A task unrolled over ``iterations`` iterations from one of its states (module
    docstring), stored level by level: ``level(k)[column]`` for the columns of
    :data:`COLUMNS`; the nodes of level k+1 are the children of level k's nodes, in order
    (a node's children in its table node's slot order). The whole-tree arrays (``kind``,
    ``node``, ... and ``first``, the first child of each node) are assembled on demand."""

    def __init__(self, table: TaskTable, iterations: int, levels: list[dict[str, np.ndarray]]) -> None:
        self.table = table
        self.iterations = iterations
        self._levels = levels
        sizes = [lv["kind"].size for lv in levels]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.levels = tuple(range(int(offsets[i]), int(offsets[i + 1])) for i in range(len(sizes)))

    def level(self, k: int) -> dict[str, np.ndarray]:
        return self._levels[k]

    @property
    def n_nodes(self) -> int:
        return self.levels[-1].stop

    def _column(self, name: str) -> np.ndarray:
        return np.concatenate([lv[name] for lv in self._levels])

    @cached_property
    def kind(self) -> np.ndarray:
        return self._column("kind")

    @cached_property
    def node(self) -> np.ndarray:
        """The table node of every tree node (-1 at a leaf)."""
        return np.where(self.kind == LEAF, -1, self._column("node"))

    @cached_property
    def count(self) -> np.ndarray:
        return self._column("count")

    @cached_property
    def slot(self) -> np.ndarray:
        return self._column("slot")

    @cached_property
    def ends(self) -> np.ndarray:
        return self._column("ends")

    @cached_property
    def state(self) -> np.ndarray:
        return self._column("state")

    @cached_property
    def first(self) -> np.ndarray:
        """The first child of every node (-1 at a leaf)."""
        out = []
        for lv, nxt in zip(self._levels, self.levels[1:] + (range(self.n_nodes, self.n_nodes),)):
            c = lv["count"].astype(np.int64)
            out.append(np.where(c > 0, nxt.start + np.cumsum(c) - c, -1))
        return np.concatenate(out)

    @cached_property
    def counts(self) -> dict[str, int]:
        """Nodes by kind, and the leaves where the task is complete or the horizon is reached."""
        nodes = chance = decision = leaves = complete = 0
        for lv in self._levels:
            kind = lv["kind"]
            nodes += kind.size
            chance += int(np.count_nonzero(kind == CHANCE))
            decision += int(np.count_nonzero(kind == DECISION))
            leaf = kind == LEAF
            leaves += int(np.count_nonzero(leaf))
            complete += int(np.count_nonzero(lv["state"][leaf] == self.table.done))
        return {"nodes": nodes, "chance": chance, "decision": decision, "leaves": leaves, "complete": complete,
                "horizon": leaves - complete}

    def solve(self, p: np.ndarray, cost: np.ndarray, terminal: np.ndarray | None = None,
              policy: np.ndarray | None = None, tol: float = 1e-12) -> TreeValues:
        """Backward induction: ``p[n, k]`` the chance probabilities of the table
        (:meth:`TaskTable.chance_probabilities`), ``cost[n]`` the stage cost of each table leaf
        (:meth:`TaskTable.cost`), ``terminal[s]`` the value of a leaf at the horizon in state s
        (default 0), ``policy[n]`` a slot per table decision node to follow instead of
        choosing the cheapest branch (ties: the first slot within ``tol``, relative)."""
        table = self.table
        p = np.asarray(p, dtype=float)
        cost = np.asarray(cost, dtype=float)
        if p.shape != table.children.shape or cost.shape != (table.n_nodes,):
            raise InvalidGameError(f"p must have shape {table.children.shape} and cost ({table.n_nodes},), "
                                   f"got {p.shape} and {cost.shape}")
        end = np.zeros(table.n_states + 1)
        if terminal is not None:
            terminal = np.asarray(terminal, dtype=float)
            if terminal.shape != (table.n_states,):
                raise InvalidGameError(f"terminal values: one per state ({table.n_states}), got shape {terminal.shape}")
            end[:-1] = terminal
        p_flat = p.ravel()
        cost_ext = np.append(cost, 0.0)  # index -1: no iteration ends on the edge
        levels = self._levels
        values: list[np.ndarray] = [None] * len(levels)  # type: ignore[list-item]
        choices: list[np.ndarray] = [None] * len(levels)  # type: ignore[list-item]
        below = None  # q of the level below: edge cost + value, per node
        for k in range(len(levels) - 1, -1, -1):
            lv = levels[k]
            kind = lv["kind"]
            leaf = kind == LEAF
            v = np.zeros(kind.size)
            choice = np.full(kind.size, -1, dtype=np.int8)
            if leaf.any():
                v[leaf] = end[lv["state"][leaf]]
            if below is not None:
                q, w = below
                inner = np.flatnonzero(~leaf) if leaf.any() else None
                counts = lv["count"] if inner is None else lv["count"][inner]
                ikind = kind if inner is None else kind[inner]
                value, decided = _reduce(q, w, counts, ikind, None if policy is None else
                                         policy[lv["node"] if inner is None else lv["node"][inner]], tol)
                if inner is None:
                    v, choice = value, decided
                else:
                    v[inner] = value
                    choice[inner] = decided
            values[k], choices[k] = v, choice
            if k:
                below = (v + cost_ext[lv["ends"]], p_flat[lv["edge"]])
        return TreeValues(values, choices)

    def path_costs(self, cost: np.ndarray, terminal: np.ndarray | None = None) -> np.ndarray:
        """The cost along the path from the root to every node (the iteration costs paid on
        the way, plus, at a leaf, its terminal value): a leaf's payoff in a format that has
        payoffs at the leaves only (a Gambit file, OpenSpiel)."""
        cost_ext = np.append(np.asarray(cost, dtype=float), 0.0)
        end = np.zeros(self.table.n_states + 1)
        if terminal is not None:
            end[:-1] = terminal
        out = []
        total = np.zeros(1)
        for k, lv in enumerate(self._levels):
            if k:
                above = self._levels[k - 1]
                inner = above["kind"] != LEAF
                total = np.repeat(total[inner], above["count"][inner]) + cost_ext[lv["ends"]]
            out.append(total + np.where(lv["kind"] == LEAF, end[lv["state"]], 0.0))
        return np.concatenate(out)


def _reduce(q: np.ndarray, w: np.ndarray, counts: np.ndarray, kind: np.ndarray, follow: np.ndarray | None,
            tol: float) -> tuple[np.ndarray, np.ndarray]:
    """One level of backward induction: the value of each inner node from its children's q
    (contiguous, ``counts`` per node): the w-weighted sum at a chance node, the minimum (or
    the ``follow`` slot) at a choice node; and the slot chosen (-1 at a chance node)."""
    chance = kind == CHANCE
    all_chance, no_chance = bool(chance.all()), not chance.any()
    c = int(counts[0])
    decided = np.full(counts.size, -1, dtype=np.int8)
    if np.all(counts == c):  # c children each: column j of the children is q[j::c]
        cols = [q[j::c] for j in range(c)]
        expected = None
        if not no_chance:
            expected = w[0::c] * cols[0]
            for j in range(1, c):
                expected += w[j::c] * cols[j]
        if all_chance:
            return expected, decided
        if follow is None:
            taken = cols[0].copy()
            for j in range(1, c):
                np.minimum(taken, cols[j], out=taken)
            limit = taken + tol * np.maximum(1.0, np.abs(taken))
            choice = np.full(counts.size, c - 1, dtype=np.int8)
            for j in range(c - 2, -1, -1):
                choice[cols[j] <= limit] = j
        else:
            choice = np.maximum(follow, 0).astype(np.int8)
            taken = q.reshape(-1, c)[np.arange(counts.size), choice]
    else:
        starts = np.cumsum(counts, dtype=np.int64) - counts
        expected = None if no_chance else np.add.reduceat(w * q, starts)
        if all_chance:
            return expected, decided
        if follow is None:
            taken = np.minimum.reduceat(q, starts)
            limit = np.repeat(taken + tol * np.maximum(1.0, np.abs(taken)), counts)
            slots = np.arange(q.size) - np.repeat(starts, counts)
            choice = np.minimum.reduceat(np.where(q <= limit, slots, np.iinfo(np.int64).max), starts).astype(np.int8)
        else:
            choice = np.maximum(follow, 0).astype(np.int8)
            taken = q[starts + choice]
    if no_chance:
        return taken, choice
    return np.where(chance, expected, taken), np.where(chance, -1, choice).astype(np.int8)


def _expansions(table: TaskTable) -> tuple[np.ndarray, ...]:
    """For every table node with children, its children in the tree, twice: when the iteration
    that may end below it is followed by another (variant 0) and when it is the last one
    (variant 1). An iteration's leaf becomes the next state's root in variant 0 (unless the task
    is complete), a leaf of the tree in variant 1. Returns per (variant * n_nodes + node) the
    block start and size, the iterations each child adds (0 or 1), and per child the columns
    of :data:`COLUMNS` but the count."""
    n, width = table.children.shape
    rows, slots = np.nonzero(table.children >= 0)
    child = table.children[rows, slots]
    kind = table.kind[child]
    ending = kind == LEAF
    nxt = np.where(ending, table.next_state[child], table.node_state[child])
    live = ending & (nxt != table.done)
    blocks = []
    for last in (False, True):
        goes_on = live & (not last)
        node = np.where(goes_on, table.root[np.clip(nxt, 0, table.n_states - 1)], np.where(ending, 0, child))
        blocks.append((ending.astype(np.int16), node.astype(np.int32),
                       np.where(goes_on, table.kind[node], kind).astype(np.int8), slots.astype(np.int8),
                       np.where(ending, child, -1).astype(np.int32), nxt.astype(np.int32),
                       (rows * width + slots).astype(np.int32)))
    count = np.bincount(rows, minlength=n)
    start = np.cumsum(count) - count
    columns = [np.concatenate([a, b]) for a, b in zip(*blocks)]
    return (np.concatenate([start, start + child.size]), np.concatenate([count, count]).astype(np.int8), *columns)


def unroll(table: TaskTable, iterations: int, state: int = 0, max_nodes: int = MAX_NODES) -> TaskTree:
    """The task of ``table`` unrolled over ``iterations`` iterations from its state index
    ``state`` (default: the initial state), a level at a time: each level's children are
    copied from the table's blocks of children (:func:`_expansions`)."""
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise InvalidGameError(f"iterations must be an integer >= 1, got {iterations!r}")
    if not 0 <= state < table.n_states:
        raise InvalidGameError(f"state must be a state index in 0..{table.n_states - 1}, got {state!r}")
    start, size, e_inc, *e_columns = _expansions(table)
    names = ("node", "kind", "slot", "ends", "state", "edge")
    n = table.n_nodes
    root = int(table.root[state])
    level = {"node": np.array([root], dtype=np.int32), "kind": np.array([table.kind[root]], dtype=np.int8),
             "slot": np.zeros(1, dtype=np.int8), "ends": np.array([-1], dtype=np.int32),
             "state": np.array([state], dtype=np.int32), "edge": np.zeros(1, dtype=np.int32)}
    played = np.zeros(1, dtype=np.int16)
    levels: list[dict[str, np.ndarray]] = []
    total = 1
    while True:
        levels.append(level)
        leaf = level["kind"] == LEAF
        inner = np.flatnonzero(~leaf) if leaf.any() else None
        nodes = level["node"] if inner is None else level["node"][inner]
        before = played if inner is None else played[inner]
        key = np.where(before + 1 < iterations, nodes, nodes + n)
        c = size[key]
        if inner is None:
            level["count"] = c
        else:
            count = np.zeros(leaf.size, dtype=np.int8)
            count[inner] = c
            level["count"] = count
        if c.size == 0:
            break
        width = int(c[0])
        uniform = bool(np.all(c == width))
        children = c.size * width if uniform else int(c.sum(dtype=np.int64))
        total += children
        if total > max_nodes:
            raise InvalidGameError(f"the tree of {iterations} iterations has more than {max_nodes:,} nodes; give fewer iterations")
        first = start[key]
        if uniform:  # a matrix of children
            idx = (first[:, None] + np.arange(width, dtype=first.dtype)).ravel()
            played = np.repeat(before, width) + e_inc[idx]
        else:
            offsets = np.cumsum(c, dtype=np.int64) - c
            idx = np.repeat(first - offsets, c) + np.arange(children)
            played = np.repeat(before, c) + e_inc[idx]
        level = {name: col[idx] for name, col in zip(names, e_columns)}
    for lv in levels:
        for a in lv.values():
            a.setflags(write=False)
    return TaskTree(table, int(iterations), levels)

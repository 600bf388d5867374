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
contiguous), built a level at a time with numpy: no node objects. A node is stored as one
integer, its *key*: the table's child it copies (which table node, in which slot, and whether
the iteration it ends is followed by another) and the iterations played before it. What a node
is (:data:`COLUMNS`), how many children it has and which keys they are depend on its key alone,
so the tree's columns are small per-key tables read at the nodes' keys, a level's children are
its keys' rows of the key table of children, and the tree's size (nodes of each kind) is
counted over the keys before anything is built. So does a node's subtree, hence its value and
choice: backward induction runs over the keys a level holds, bottom up (each distinct subtree
solved once, its branches summed and compared in slot order as node by node), and every node
takes its key's value and choice. For the puzzle with nothing forced or completed within 6
iterations (3 x 3 branches each) that is 797,161 nodes.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.methods.tabular import CHANCE, DECISION, LEAF, TaskTable

__all__ = ["BYTES_PER_NODE", "MAX_NODES", "TaskTree", "TreeValues", "unroll"]

#: Trees larger than this are refused before anything is built.
MAX_NODES = 100_000_000
#: Peak memory a node takes while its tree is built and solved: its key, value and choice kept,
#: and the levels' working arrays (the peak over the nodes at d = 7 and 8 of ``bench/tree.py``'s
#: puzzle: 21.6 and 21.3 bytes).
BYTES_PER_NODE = 22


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


#: The columns of a node: the table node (at a leaf: 0), kind, children count, slot in the
#: parent, the table leaf of the iteration ending on the edge into the node (-1: none), the state
#: the node is in (at a leaf: the state reached, ``table.done`` if complete) and the flat index of
#: its branch in the table's chance probabilities (parent's table node * width + slot).
COLUMNS = ("node", "kind", "count", "slot", "ends", "state", "edge")


class _Keys:
    """The keys of a tree over ``iterations`` iterations (module docstring): key
    ``played * rows + row`` for ``row`` a row of the table's children (:func:`_expansions`; the
    last row the root of ``state``) reached after ``played`` iterations. :meth:`children_of`
    gives any keys' children; :meth:`tabulate` the per-key tables of the keys below a bound:
    the :data:`COLUMNS` (``columns``), the keys of the children in slot order (``children``,
    -1 after the last) and a class per key (``code``: a level's nodes alike, of one kind and
    count, share it)."""

    def __init__(self, table: TaskTable, iterations: int, state: int) -> None:
        self.start, self.size, self.inc, self.row_columns = _expansions(table, state)
        self.rows = self.row_columns["kind"].size
        self.iterations, self.n_nodes, self.done = iterations, table.n_nodes, table.done
        self.width = table.children.shape[1]

    def children_of(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per key, its count of children and their keys (a row each, -1 after the last)."""
        played, row = np.divmod(keys, self.rows)
        kind, node = self.row_columns["kind"][row], self.row_columns["node"][row].astype(np.int64)
        block = np.where(played + 1 < self.iterations, node, node + self.n_nodes)
        count = np.where((kind != LEAF) & (played < self.iterations), self.size[block], 0).astype(np.int8)
        children = np.full((keys.size, self.width), -1, dtype=np.int64)
        for j in range(self.width):
            has = count > j
            child_row = self.start[block[has]] + j
            children[has, j] = (played[has] + self.inc[child_row]) * self.rows + child_row
        return count, children

    def tabulate(self, n_keys: int) -> None:
        every = np.arange(n_keys, dtype=np.int64)
        count, self.children = self.children_of(every)
        self.columns = {name: col[every % self.rows] for name, col in self.row_columns.items()}
        self.columns["count"] = count
        self.code = count.astype(np.int64) * 4 + self.columns["kind"]

    def own(self, keys: np.ndarray) -> np.ndarray:
        """Per key, whether it is a chance, choice, complete leaf or horizon leaf node."""
        kind = self.row_columns["kind"][keys % self.rows]
        complete = self.row_columns["state"][keys % self.rows] == self.done
        return np.stack([kind == CHANCE, kind == DECISION, (kind == LEAF) & complete, (kind == LEAF) & ~complete],
                        axis=1).astype(float)

    def shape(self, present: np.ndarray) -> tuple[bool, int, int]:
        """Of a level whose distinct keys are ``present`` (tabulated): whether all its nodes
        are inner, their common count of children (0: all leaves, -1: different counts) and
        their common kind (-1: both)."""
        code = self.code[present]
        inner = code[code % 4 != LEAF]
        if inner.size == 0:
            return False, 0, LEAF
        c, kind = inner // 4, inner % 4
        return (inner.size == code.size, int(c[0]) if c.min() == c.max() else -1,
                int(kind[0]) if kind.min() == kind.max() else -1)


#: When a tree is refused, its levels are counted to its end, up to this many.
COUNTED_LEVELS = 10_000


def _count(keys: _Keys, root: int, max_nodes: int) -> tuple[list[np.ndarray], np.ndarray]:
    """The distinct keys of each level of the tree from key ``root``, and its nodes of each
    kind (chance, choice, complete and horizon leaves), counted top down over those keys (a
    key's nodes in a level: the sum of its parents' keys' nodes): nothing per node. Above
    ``max_nodes`` nodes the tree is refused with its size (its whole count, if it ends within
    :data:`COUNTED_LEVELS` levels)."""
    present = [np.array([root], dtype=np.int64)]
    frontier, nodes = present[0], np.ones(1)  # the keys of a level and how many nodes each has there
    total = keys.own(frontier)[0]
    depth, ended = 1, True
    while True:
        children = keys.children_of(frontier)[1]
        has = children >= 0
        if not has.any():
            break
        if total.sum() > max_nodes and (depth >= COUNTED_LEVELS or total.sum() >= 2**53):  # counted far enough
            ended = False
            break
        frontier, where = np.unique(children[has], return_inverse=True)
        nodes = np.bincount(where, weights=np.repeat(nodes, has.sum(axis=1))).astype(float)
        total = total + nodes @ keys.own(frontier)
        depth += 1
        if total.sum() <= max_nodes:
            present.append(frontier)
    n = float(total.sum())
    if n > max_nodes:
        exact = ended and n < 2**53
        need = n * BYTES_PER_NODE / 2**30
        memory = (f"{need * 1024:,.1f} MiB" if need < 1 else f"{need:,.1f} GiB" if need < 1e6 else f"{need:.3g} GiB")
        raise InvalidGameError(f"the tree of {keys.iterations} iterations has {f'{int(n):,}' if exact else f'more than {n:.3g}'} "
                               f"nodes, {'about' if exact else 'more than'} {memory} to build and solve "
                               f"({BYTES_PER_NODE} bytes a node); at most {max_nodes:,} nodes: give fewer iterations")
    return present, total


class TaskTree:
    """A task unrolled over ``iterations`` iterations from one of its states (module
    docstring), stored level by level as the nodes' keys (``keys[k]``); ``level(k)[column]``
    for the columns of :data:`COLUMNS`; the nodes of level k+1 are the children of level k's
    nodes, in order (a node's children in its table node's slot order). The whole-tree arrays
    (``kind``, ``node``, ... and ``first``, the first child of each node) are assembled on
    demand."""

    def __init__(self, table: TaskTable, iterations: int, keys: _Keys, levels: list[np.ndarray],
                 present: list[np.ndarray], total: np.ndarray) -> None:
        self.table = table
        self.iterations = iterations
        self._keys = keys
        self.keys = tuple(levels)
        self._present = present  # the distinct keys of each level
        self._total = total  # chance, choice, complete and horizon nodes
        offsets = np.concatenate([[0], np.cumsum([lv.size for lv in levels])]).astype(np.int64)
        self.levels = tuple(range(int(offsets[i]), int(offsets[i + 1])) for i in range(len(levels)))

    def level(self, k: int) -> dict[str, np.ndarray]:
        return {name: col[self.keys[k]] for name, col in self._keys.columns.items()}

    @property
    def n_nodes(self) -> int:
        return self.levels[-1].stop

    def _column(self, name: str) -> np.ndarray:
        return self._keys.columns[name][np.concatenate(self.keys)]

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
        for keys, nxt in zip(self.keys, self.levels[1:] + (range(self.n_nodes, self.n_nodes),)):
            c = self._keys.columns["count"][keys].astype(np.int64)
            out.append(np.where(c > 0, nxt.start + np.cumsum(c) - c, -1))
        return np.concatenate(out)

    @cached_property
    def counts(self) -> dict[str, int]:
        """Nodes by kind, and the leaves where the task is complete or the horizon is reached
        (counted over the keys)."""
        chance, decision, complete, horizon = (int(x) for x in self._total)
        return {"nodes": chance + decision + complete + horizon, "chance": chance, "decision": decision,
                "leaves": complete + horizon, "complete": complete, "horizon": horizon}

    def _per_key(self, per_node: np.ndarray, column: str, fill: float = 0.0) -> np.ndarray:
        """``per_node[column]`` at every key (the table's node, leaf, state or branch of each),
        ``fill`` where the column is -1."""
        index = self._keys.columns[column]
        return np.where(index >= 0, per_node[index], fill)

    def solve(self, p: np.ndarray, cost: np.ndarray, terminal: np.ndarray | None = None,
              policy: np.ndarray | None = None, tol: float = 1e-12) -> TreeValues:
        """Backward induction: ``p[n, k]`` the chance probabilities of the table
        (:meth:`TaskTable.chance_probabilities`), ``cost[n]`` the stage cost of each table leaf
        (:meth:`TaskTable.cost`), ``terminal[s]`` the value of a leaf at the horizon in state s
        (default 0), ``policy[n]`` a slot per table decision node to follow instead of
        choosing the cheapest branch (ties: the first slot within ``tol``, relative)."""
        table, keys = self.table, self._keys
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
        kind = keys.columns["kind"]
        value = np.where(kind == LEAF, end[keys.columns["state"]], 0.0)  # per key; its subtree's, bottom up
        choice = np.full(kind.size, -1, dtype=np.int8)
        edge_cost = self._per_key(cost, "ends")
        q = value + edge_cost  # per key: the cost of the edge into it + its value
        weight = p.ravel()[keys.columns["edge"]]
        follow = None if policy is None else np.maximum(np.asarray(policy)[keys.columns["node"]], 0)
        for k in range(len(self.keys) - 2, -1, -1):  # the last level is all leaves
            at = self._present[k]
            at = at[kind[at] != LEAF]
            value[at], choice[at] = _reduce(keys.children[at], kind[at] == CHANCE, q, weight,
                                            None if follow is None else follow[at], tol)
            q[at] = value[at] + edge_cost[at]
        values = [np.take(value, at) for at in self.keys]  # every node its key's
        choices = [np.full(at.size, -1, dtype=np.int8) if keys.shape(present)[2] in (CHANCE, LEAF) else
                   np.take(choice, at) for at, present in zip(self.keys, self._present)]
        return TreeValues(values, choices)

    def path_costs(self, cost: np.ndarray, terminal: np.ndarray | None = None) -> np.ndarray:
        """The cost along the path from the root to every node (the iteration costs paid on
        the way, plus, at a leaf, its terminal value): a leaf's payoff in a format that has
        payoffs at the leaves only (a Gambit file, OpenSpiel)."""
        edge_cost = self._per_key(np.asarray(cost, dtype=float), "ends")
        end = np.zeros(self.table.n_states + 1)
        if terminal is not None:
            end[:-1] = terminal
        leaf_value = np.where(self._keys.columns["kind"] == LEAF, end[self._keys.columns["state"]], 0.0)
        out = []
        total = np.zeros(1)
        for k, at in enumerate(self.keys):
            if k:  # a leaf has no children: np.repeat drops it
                total = np.repeat(total, self._keys.columns["count"][self.keys[k - 1]]) + edge_cost[at]
            out.append(total + leaf_value[at])
        return np.concatenate(out)


def _reduce(children: np.ndarray, chance: np.ndarray, q: np.ndarray, weight: np.ndarray, follow: np.ndarray | None,
            tol: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of backward induction at the keys whose ``children`` (a row each, -1 after
    the last) are solved, from the children's edge cost + value ``q``: the ``weight``-ed sum at
    a chance node, the minimum (or the ``follow`` slot) at a choice node; and the slot chosen
    (-1 at a chance node). The sum and the minimum run over the slots in order, as they would
    node by node."""
    has = children >= 0
    qs = q[children]  # after the last child: any key's, not used
    expected = np.zeros(children.shape[0])
    for j in range(children.shape[1]):
        expected += np.where(has[:, j], weight[children[:, j]] * qs[:, j], 0.0)
    if follow is None:
        qs = np.where(has, qs, np.inf)
        taken = qs.min(axis=1)
        choice = np.argmax(qs <= (taken + tol * np.maximum(1.0, np.abs(taken)))[:, None], axis=1)
    else:
        choice = follow
        taken = qs[np.arange(children.shape[0]), choice]
    return np.where(chance, expected, taken), np.where(chance, -1, choice).astype(np.int8)


def _expansions(table: TaskTable, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """For every table node with children, its children in the tree, twice: when the iteration
    that may end below it is followed by another (variant 0) and when it is the last one
    (variant 1). An iteration's leaf becomes the next state's root in variant 0 (unless the task
    is complete), a leaf of the tree in variant 1. Returns per (variant * n_nodes + node) the
    first row of its children and their number, per row the iterations it adds (0 or 1), and
    the rows' columns of :data:`COLUMNS` but the count; the last row is the root of ``state``."""
    n, width = table.children.shape
    parent, slots = np.nonzero(table.children >= 0)
    child = table.children[parent, slots]
    kind = table.kind[child]
    ending = kind == LEAF
    nxt = np.where(ending, table.next_state[child], table.node_state[child])
    live = ending & (nxt != table.done)
    blocks = []
    for last in (False, True):
        goes_on = live & (not last)
        node = np.where(goes_on, table.root[np.clip(nxt, 0, table.n_states - 1)], np.where(ending, 0, child))
        blocks.append((node, np.where(goes_on, table.kind[node], kind), slots, np.where(ending, child, -1), nxt,
                       parent * width + slots))
    root = int(table.root[state])
    blocks.append(([root], [table.kind[root]], [0], [-1], [state], [0]))
    dtypes = (np.int32, np.int8, np.int8, np.int32, np.int32, np.int32)
    names = ("node", "kind", "slot", "ends", "state", "edge")
    rows = {name: np.concatenate([b[i] for b in blocks]).astype(dtype) for i, (name, dtype) in enumerate(zip(names, dtypes))}
    count = np.bincount(parent, minlength=n)
    first = np.cumsum(count) - count
    inc = np.concatenate([ending, ending, [False]]).astype(np.int64)
    return np.concatenate([first, first + child.size]), np.concatenate([count, count]), inc, rows


def unroll(table: TaskTable, iterations: int, state: int = 0, max_nodes: int = MAX_NODES) -> TaskTree:
    """The task of ``table`` unrolled over ``iterations`` iterations from its state index
    ``state`` (default: the initial state): its size counted over the keys first (refused above
    ``max_nodes``), then a level at a time, each level's keys the rows of its parents' keys in
    the key table of children."""
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise InvalidGameError(f"iterations must be an integer >= 1, got {iterations!r}")
    if not 0 <= state < table.n_states:
        raise InvalidGameError(f"state must be a state index in 0..{table.n_states - 1}, got {state!r}")
    iterations = int(iterations)
    keys = _Keys(table, iterations, state)
    root = keys.rows - 1  # the root row, no iteration played
    present, total = _count(keys, root, max_nodes)
    keys.tabulate(int(max(p.max() for p in present)) + 1)
    levels = [np.array([root], dtype=np.int64)]
    for k in range(len(present)):
        at = levels[k]
        all_inner, c, _ = keys.shape(present[k])
        inner = None if all_inner or c == 0 else np.flatnonzero(np.take(keys.columns["kind"], at) != LEAF)
        if c == 0:
            break
        rows = np.take(keys.children, at if inner is None else at[inner], axis=0)
        if c > 0:
            nxt = (rows if c == keys.children.shape[1] else rows[:, :c]).ravel()
        else:
            rows = rows.ravel()
            nxt = rows[rows >= 0]
        levels.append(nxt)
    for lv in levels:
        lv.setflags(write=False)
    return TaskTree(table, iterations, keys, levels, present, total)

"""A finite task in array form: every state reachable from the initial one, and the tree of the
iteration played from each (the task protocol of :mod:`hrcopt.core.task`, tabulated once).

The Bellman method (Eq. 8), the exact evaluator and the vectorised Monte Carlo work on this
form, whatever the task. Within the iteration of a state the agents act in the task's order:

* a *human* node is a chance node: the human's action is drawn from its behaviour model
  (probabilities given later, per model: the table does not depend on them);
* a *robot* node is a decision node: a policy chooses the action;
* a *leaf* is where the iteration ends (every agent acted, or the task was completed before:
  the puzzle's last cube placed by the human), with the next state and the moves' record.

Nodes are numbered state by state in depth-first order (a parent before its children), and
``depth[n]`` is the number of actions taken in the iteration before node n, so that the
forward pass (probabilities of reaching a node) and the backward pass (backward induction)
go depth by depth over all states at once. ``slot`` k of a node is its k-th legal action.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from hrcopt.core.records import GameRecord, IterationRecord
from hrcopt.core.task import State, Task, Turn
from hrcopt.errors import InvalidGameError

CHANCE, DECISION, LEAF = 0, 1, 2
MAX_STATES = 200_000

#: The per-leaf measures tabulated for every task (additive over iterations).
HUMAN_ACTIONS_MEASURE = "human_actions"


@dataclass(frozen=True, eq=False)
class TaskTable:
    """The array form of a finite task (see the module docstring).

    ``states[i]`` the reachable non-complete states (0: the initial state; index
    ``len(states)`` stands for "complete"); per node n: ``node_state``, ``kind`` (CHANCE,
    DECISION, LEAF), ``agent`` (index in the order; -1 at a leaf), ``depth``, ``legal[n]`` its
    legal actions, ``children[n, k]`` the node reached by slot k (-1: none); per leaf:
    ``next_state`` and ``records[n]`` (the iteration's moves); ``root[i]`` the root node of
    state i's iteration."""

    task: Any
    states: tuple[State, ...]
    index: Mapping[State, int]
    node_state: np.ndarray
    kind: np.ndarray
    agent: np.ndarray
    depth: np.ndarray
    legal: tuple[tuple[str, ...], ...]
    children: np.ndarray
    next_state: np.ndarray
    records: tuple[IterationRecord | None, ...]
    root: np.ndarray
    turns: tuple[Turn, ...] = field(repr=False, default=())

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def done(self) -> int:
        """The index standing for the completed task."""
        return len(self.states)

    @property
    def n_nodes(self) -> int:
        return int(self.kind.size)

    @property
    def max_depth(self) -> int:
        return int(self.depth.max()) if self.depth.size else 0

    @cached_property
    def leaves(self) -> np.ndarray:
        return np.flatnonzero(self.kind == LEAF)

    @cached_property
    def decisions(self) -> np.ndarray:
        return np.flatnonzero(self.kind == DECISION)

    @cached_property
    def chances(self) -> np.ndarray:
        return np.flatnonzero(self.kind == CHANCE)

    def measure(self, name: str) -> np.ndarray:
        """Per node, the value of an additive metric (the task's own or the catalogue's) on the
        leaf's record (0 elsewhere); ``"human_actions"`` counts the human moves (N_ha of Eq. 17).
        A metric that does not add up over iterations is refused: its total is not the sum of
        the leaves'."""
        if name != HUMAN_ACTIONS_MEASURE:
            from hrcopt.metrics import get_metric

            metric = get_metric(name, self.task)
            if not (metric.additive and metric.measurable):
                raise InvalidGameError(f"metric {name!r} is not a sum over iterations "
                                       f"({metric.not_additive or 'it is not declared additive'}): its total over a "
                                       "task is not the sum of its iterations' values")
        return self._measures(name)

    def largest(self, name: str) -> bool:
        """Whether a game's value of the metric ``name`` is its largest iteration's
        (:attr:`Metric.largest`) rather than the sum of its iterations'."""
        from hrcopt.metrics import get_metric

        return name != HUMAN_ACTIONS_MEASURE and get_metric(name, self.task).largest

    def iteration_values(self, name: str) -> np.ndarray:
        """Per node, the metric on the leaf's iteration (0 elsewhere), for a metric that adds up
        over iterations (:meth:`measure`) or whose game value is the largest of them
        (:meth:`largest`)."""
        return self._measures(name) if self.largest(name) else self.measure(name)

    def _measures(self, name: str) -> np.ndarray:
        cache = self.__dict__.setdefault("_measure_cache", {})
        if name not in cache:
            out = np.zeros(self.n_nodes)
            if name == HUMAN_ACTIONS_MEASURE:
                for n in self.leaves:
                    out[n] = sum(1 for m in self.records[n].moves if m.kind == "human")  # type: ignore[union-attr]
            else:
                from hrcopt.metrics import get_metric

                metric = get_metric(name, self.task)
                for n in self.leaves:
                    out[n] = metric(GameRecord((self.records[n],)))  # type: ignore[arg-type]
            out.setflags(write=False)
            cache[name] = out
        return cache[name]

    def cost(self, weights: Mapping[str, float]) -> np.ndarray:
        """Per node, sum_m eps_m M_m of the leaf's iteration (the stage cost of Eq. 8)."""
        total = np.zeros(self.n_nodes)
        for name, eps in weights.items():
            if eps:
                total = total + float(eps) * self.measure(name)
        return total

    # -- the humans' probabilities and the robot's policy ----------------------------------------
    def chance_probabilities(self, behaviour: Callable[[State, Any], Mapping[str, float]]) -> np.ndarray:
        """``p[n, k]``: the probability of slot k at every chance node n, from
        ``behaviour(state, agent) -> {action: probability}`` (the human's model, which sees
        the state at the start of the iteration). Rows of other nodes are 0."""
        width = self.children.shape[1]
        p = np.zeros((self.n_nodes, width))
        cache: dict[tuple[int, int], Mapping[str, float]] = {}
        for n in self.chances:
            key = (int(self.node_state[n]), int(self.agent[n]))
            probs = cache.get(key)
            if probs is None:
                state = self.states[key[0]]
                probs = behaviour(state, self.task.agents[key[1]])
                cache[key] = probs
            for k, a in enumerate(self.legal[n]):
                p[n, k] = float(probs.get(a, 0.0))
            total = p[n].sum()
            if total <= 0:
                raise InvalidGameError(
                    f"the behaviour of {self.task.agents[key[1]].name!r} gives no probability to any of its legal actions "
                    f"{', '.join(self.legal[n])} in state {self.states[key[0]]!r}"
                )
            p[n] /= total
        return p

    def iid_probabilities(self, theta: np.ndarray, actions: Sequence[str]) -> np.ndarray:
        """``p[q, n, k]`` for Q humans who each play the same probabilities in every state:
        ``theta[q, i]`` the probability of ``actions[i]``, restricted at every chance node to its
        legal actions and renormalised (:meth:`chance_probabilities` of a behaviour that does
        not read the state, for Q behaviours at once; an action not in ``actions`` gets 0).
        InvalidGameError if a row gives no legal action of a chance node any probability."""
        actions = tuple(actions)
        theta = np.asarray(theta, dtype=float).reshape(-1, len(actions))
        slots = self.__dict__.setdefault("_iid_slots", {}).get(actions)  # per table, as its cached properties
        if slots is None:
            width = self.children.shape[1]
            index = {a: i for i, a in enumerate(actions)}
            slots = np.array([[index.get(a, len(actions)) for a in self.legal[n]] + [len(actions)] * (width - len(self.legal[n]))
                              for n in self.chances], dtype=np.int64).reshape(len(self.chances), width)
            self.__dict__["_iid_slots"][actions] = slots  # len(actions): no action (probability 0)
        rows = np.concatenate([theta, np.zeros((len(theta), 1))], axis=1)[:, slots]
        total = rows.sum(axis=2, keepdims=True)
        if np.any(total <= 0):
            q, c = np.argwhere(total[:, :, 0] <= 0)[0]
            n = int(self.chances[c])
            raise InvalidGameError(f"human {q}'s probabilities {theta[q].tolist()} over {', '.join(actions)} give none to the legal "
                                   f"actions {', '.join(self.legal[n])} in state {self.states[int(self.node_state[n])]!r}")
        p = np.zeros((len(theta), self.n_nodes, self.children.shape[1]))
        p[:, self.chances] = rows / total
        return p

    def policy_from(self, choose: Callable[[Turn], str]) -> np.ndarray:
        """``policy[n]``: the slot a chooser picks at every decision node (-1 elsewhere)."""
        policy = np.full(self.n_nodes, -1, dtype=np.int64)
        for n in self.decisions:
            action = choose(self.turns[n])
            try:
                policy[n] = self.legal[n].index(action)
            except ValueError:
                raise InvalidGameError(
                    f"the robot chose {action!r}, which is not legal at this point ({', '.join(self.legal[n])})"
                ) from None
        return policy

    @cached_property
    def decision_widths(self) -> np.ndarray:
        """The number of legal actions at each decision node (in the order of ``decisions``)."""
        return np.array([len(self.legal[n]) for n in self.decisions], dtype=np.int64)

    def check_policy(self, policy: np.ndarray) -> np.ndarray:
        policy = np.asarray(policy, dtype=np.int64)
        if policy.shape != (self.n_nodes,):
            raise InvalidGameError(f"a policy has one slot per node ({self.n_nodes}), got shape {policy.shape}")
        chosen = policy[self.decisions]
        width = self.decision_widths
        if np.any((chosen < 0) | (chosen >= width)):
            bad = int(self.decisions[np.flatnonzero((chosen < 0) | (chosen >= width))[0]])
            raise InvalidGameError(f"the policy's slot {int(policy[bad])} at a decision node is not one of its {len(self.legal[bad])} legal actions")
        return policy

    def edge_weights(self, p: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """``w[..., n, k]``: the probability of taking slot k at node n (p at chance nodes, 0/1
        by the policy at decision nodes); ``p`` [..., nodes, width] and ``policy`` [...,
        nodes] with the same leading axes (one problem, or many at once)."""
        w = np.array(p, dtype=float)
        d = self.decisions
        w[..., d, :] = np.asarray(policy)[..., d, None] == np.arange(w.shape[-1])
        return w

    def reach(self, w: np.ndarray) -> np.ndarray:
        """``r[..., n]``: the probability of reaching node n from the root of its state's
        iteration, for the edge weights ``w`` [..., nodes, width]."""
        r = np.zeros(w.shape[:-1])
        r[..., self.root] = 1.0
        for d in range(self.max_depth):
            nodes = np.flatnonzero((self.depth == d) & (self.kind != LEAF))
            kids = self.children[nodes]
            ok = kids >= 0
            r[..., kids[ok]] = (r[..., nodes, None] * w[..., nodes, :])[..., ok]  # a node has one parent
        return r

    def transition(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, reach): ``P[..., s, s']`` over the states and the completed task (last column)
        for the edge weights ``w`` [..., nodes, width], and the reach probability of every node
        (:meth:`reach`)."""
        r = self.reach(w)
        leaves = self.leaves
        P = np.zeros((*w.shape[:-2], self.n_states, self.n_states + 1))
        at = (Ellipsis, self.node_state[leaves], self.next_state[leaves])
        np.add.at(P, at, r[..., leaves])  # type: ignore[arg-type]  # numpy's stubs take no tuple index in ufunc.at
        return P, r

    def state_of(self, n: int) -> State:
        return self.states[int(self.node_state[n])]

    @cached_property
    def _nodes(self) -> dict[tuple[int, tuple[str, ...]], int]:
        return {(int(self.node_state[n]), t.actions): n for n, t in enumerate(self.turns)}

    def node(self, state: State, actions: tuple[str, ...] = ()) -> int:
        """The node reached in ``state``'s iteration after ``actions``."""
        try:
            return self._nodes[(self.index[state], tuple(actions))]
        except KeyError:
            raise InvalidGameError(f"no node for {state!r} after {tuple(actions)} in the task's table "
                                   "(a state or actions the task's legal play never reaches)") from None


def tabulate(task: Task, max_states: int = MAX_STATES) -> TaskTable:
    """The array form of ``task``: every state reachable from the initial one by legal play
    (all humans' and robots' actions), and each state's iteration tree. InvalidGameError if
    there are more than ``max_states`` states (the task is not small enough to tabulate)."""
    start = task.initial_state()
    if start.complete:
        raise InvalidGameError(f"task {getattr(task, 'name', task)!r} is complete from the start: nothing to play")
    states: list[State] = [start]
    index: dict[State, int] = {start: 0}
    kind: list[int] = []
    agent: list[int] = []
    depth: list[int] = []
    node_state: list[int] = []
    legal: list[tuple[str, ...]] = []
    children: list[list[int]] = []
    leaf_next: list[object] = []
    records: list[IterationRecord | None] = []
    turns: list[Turn] = []
    roots: list[int] = []
    queue: deque[int] = deque([0])
    while queue:
        s = queue.popleft()
        first = Turn.begin(states[s])
        roots.append(len(kind))
        stack: list[tuple[Turn, int, int]] = [(first, -1, -1)]
        while stack:
            turn, parent, slot = stack.pop()
            n = len(kind)
            if parent >= 0:
                children[parent][slot] = n
            node_state.append(s)
            turns.append(turn)
            depth.append(len(turn.actions))
            k = turn.agent
            if k is None:
                kind.append(LEAF)
                agent.append(-1)
                legal.append(())
                children.append([])
                records.append(turn.record())
                nxt = turn.state
                if nxt.complete:
                    leaf_next.append(-1)
                else:
                    if nxt not in index:
                        if len(states) >= max_states:
                            raise InvalidGameError(
                                f"task {getattr(task, 'name', task)!r} has more than {max_states} reachable states; "
                                "it is too large to tabulate (use the Monte Carlo engine's per-game loop)"
                            )
                        index[nxt] = len(states)
                        states.append(nxt)
                        queue.append(index[nxt])
                    leaf_next.append(index[nxt])
                continue
            who = turn.iteration.agents[k]
            kind.append(CHANCE if who.kind == "human" else DECISION)
            agent.append(k)
            actions = turn.legal_actions()
            if not actions:
                raise InvalidGameError(f"{who.kind} {who.name!r} has no legal action in state {states[s]!r}")
            legal.append(actions)
            children.append([-1] * len(actions))
            records.append(None)
            leaf_next.append(None)
            for j in reversed(range(len(actions))):
                stack.append((turn.play(actions[j]), n, j))
    width = max((len(c) for c in children), default=1) or 1
    child = np.full((len(kind), width), -1, dtype=np.int64)
    for n, c in enumerate(children):
        child[n, : len(c)] = c
    done = len(states)
    nxt = np.array([done if v == -1 else (v if v is not None else -1) for v in leaf_next], dtype=np.int64)
    arrays = [np.asarray(x, dtype=np.int64) for x in (node_state, kind, agent, depth, roots)]
    for a in (*arrays, child, nxt):
        a.setflags(write=False)
    return TaskTable(task, tuple(states), index, arrays[0], arrays[1], arrays[2], arrays[3], tuple(legal), child, nxt,
                     tuple(records), arrays[4], tuple(turns))

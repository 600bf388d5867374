"""Nash equilibrium (Sec. 4.2).

* :func:`best_response` is Eq. 9: A_i* in BR(A_-i) iff U(A_i*|A_-i) >= U(A_i|A_-i) for all A_i.
* :class:`PureNash` finds every pure-strategy Nash equilibrium of a game: profiles where every
  agent best-responds to the others. On a PIEF tree it is the subgame-perfect equilibrium (the
  paper's Nash equilibrium of a tree), which rules out non-credible threats; the equilibria of
  the tree's induced normal form, threats included, are the ``mixed-nash`` strategy's.
* :class:`SubgamePerfect` is the subgame-perfect Nash equilibrium (SPNE) of a PIEF tree by
  backward induction: at every node the agent picks the action with the highest utility,
  knowing what follows (the robot "chooses the action with the highest utility knowing the one
  chosen by the human", Sec. 5.1.5); chance nodes take the expectation.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping

import numpy as np

from hrcopt.core import generated
from hrcopt.core.iteration import Iteration
from hrcopt.core.memo import BoundedCache, Singleton, value_key
from hrcopt.core.profiles import ActionProfile
from hrcopt.core.utility import PLAIN_PYTHON_PROFILES, MetricSet, ProfileTable, UtilityFunction
from hrcopt.errors import InvalidGameError
from hrcopt.methods.extensive import Decision, ExtensiveForm, GameTree, History, Node, Terminal, TreeArrays
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies.base import (Solution, as_normal_form, best_response_mask, memoised, solution_from_cells, subgame,
                                   subgame_node)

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


class PureNash(Singleton):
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


class SubgamePerfect(Singleton):
    """SPNE by backward induction over the whole tree (Sec. 4.2).

    Ties: the chosen plan takes, at every node, the first maximising action in chi's order;
    ``alternatives`` lists the outcome of every subgame-perfect equilibrium (all ways of
    breaking ties; a chance node below a tie counts with the chosen plan's lottery), computed
    exactly; ``plan`` gives the chosen action at every choice node. With ``given`` actions
    (observed moves), the subgame they lead to is solved.

    :meth:`solve` works on the tree's array form and memoises each subgame's solution on it
    (solving once is solving every subgame: that is what backward induction does);
    :meth:`solve_readable` is the textbook recursion over the readable nodes, the reference
    the array form is tested against."""

    name = "spe"

    def solve(self, game: GameTree | NormalFormGame, given: Mapping[str, str] | None = None) -> Solution:
        if not isinstance(game, GameTree):
            raise InvalidGameError("the subgame-perfect strategy needs a game tree (method 'pief')")
        arrays = game.arrays
        key = (self, tuple(given.items())) if given else (self, ())
        found = arrays.memo.get(key)
        if found is None:
            node = subgame_node(arrays, given)
            found = arrays.memo[key] = memoised(arrays, self, node, lambda: _spe_solution(self.name, arrays, node))
        return found

    def iteration_solver(self, method: object) -> Callable[[Iteration, MetricSet, UtilityFunction, Mapping[str, str] | None],
                                                            Solution | None] | None:
        """The direct form of ``solve(method.build(iteration, metrics, utility), given)`` for
        the PIEF method (:func:`small_tree_solution`, what d_{M,S} decides a new iteration by),
        None for another method."""
        return small_tree_solution if type(method) is ExtensiveForm else None

    def solve_readable(self, game: GameTree, given: Mapping[str, str] | None = None) -> Solution:
        """The same answer as :meth:`solve`, by recursion over :class:`Decision` and
        :class:`Terminal` objects."""
        if not isinstance(game, GameTree):
            raise InvalidGameError("the subgame-perfect strategy needs a game tree (method 'pief')")
        _, sub = subgame(game, given)
        plan: dict[History, str] = {}
        values = _induce(sub.root, plan)
        path = _path(sub.root, plan)
        profile = ActionProfile(game.agents, path) if path is not None and len(path) == len(game.agents) else None
        alternatives = tuple(dict.fromkeys(
            ActionProfile(game.agents, h) for _, h, leaf in _outcomes(sub.root) if leaf and len(h) == len(game.agents)))
        return Solution(self.name, profile, tuple(float(v) for v in values), alternatives, plan)


# -- the readable recursion ------------------------------------------------------------------
def _induce(node: Node, plan: dict[History, str]) -> np.ndarray:
    """Backward induction: the value of ``node`` under the plan it fills in."""
    if isinstance(node, Terminal):
        return np.asarray(node.utilities, dtype=float)
    child_values = [_induce(c, plan) for c in node.children]
    if node.is_chance:
        assert node.probabilities is not None
        return sum((p * v for p, v in zip(node.probabilities, child_values)), np.zeros_like(child_values[0]))
    own = {a: float(v[node.agent]) for a, v in zip(node.actions, child_values)}
    choice = best_response(own)[0]
    plan[node.history] = choice
    return child_values[node.actions.index(choice)]


def _path(node: Node, plan: dict[History, str]) -> History | None:
    """The plan's terminal history from ``node`` (None when a chance node is on the way)."""
    while isinstance(node, Decision):
        if node.is_chance:
            return None
        node = node.child(plan[node.history])
    return node.history


def _outcomes(node: Node) -> list[tuple[tuple[float, ...], History, bool]]:
    """All SPE outcomes (utilities, history, whether a terminal node) of the subgame at
    ``node``. An outcome v of child c is an equilibrium outcome iff v_i >= max over the other
    children c' of the worst equilibrium value of agent i in c' (the other subgames can be
    resolved against i). A chance node is one outcome: the lottery of the chosen plan."""
    if isinstance(node, Terminal):
        return [(tuple(float(u) for u in node.utilities), node.history, True)]
    if node.is_chance:
        return [(tuple(float(v) for v in _induce(node, {})), node.history, False)]
    per_child = [_outcomes(c) for c in node.children]
    i = node.agent
    worst = [min(v[i] for v, _, _ in outs) for outs in per_child]
    result = []
    for k, outs in enumerate(per_child):
        rivals = max((w for j, w in enumerate(worst) if j != k), default=-np.inf)
        result.extend(o for o in outs if o[0][i] >= rivals - TOL)
    return result


# -- the array form ----------------------------------------------------------------------------
def backward_induction(arrays: TreeArrays, node: int = 0) -> tuple[list[tuple[float, ...]], list[int], list[bool]]:
    """Backward induction over the subgame at ``node`` of a tree in array form (the whole tree
    at the root), every node of it at once (children are numbered after their parent, so one
    pass from the last node to the first): the value of every node under the chosen plan
    (the first maximising action of the acting agent, Eq. 9, at a choice node; the
    expectation at a chance node), the chosen slot at every choice node (-1 elsewhere) and
    whether a tie at the maximum lies at or below the node (then :func:`spe_outcomes` lists
    the equilibria; otherwise the subgame has one); nodes outside the subgame hold None, -1
    and False. Memoised on the tree."""
    found = arrays.memo.get(("backward-induction", 0)) or arrays.memo.get(("backward-induction", node))
    if found is not None:
        return found
    agent, first, actions, probabilities, utilities = arrays.agent, arrays.first, arrays.actions, arrays.probabilities, arrays.utilities
    n = len(agent)
    k = range(len(arrays.agents))
    values: list = [None] * n
    choice = [-1] * n
    tie = [False] * n
    for x in range(n - 1, -1, -1) if node == 0 else reversed(arrays.subtree(node)):
        a = agent[x]
        if a < 0:
            values[x] = utilities[x]
            continue
        f = first[x]
        m = len(actions[x])
        kids = values[f: f + m]
        probs = probabilities[x]
        if probs is not None:  # a chance node is one outcome, its lottery: ties below do not count
            values[x] = tuple(sum(p * v[i] for p, v in zip(probs, kids)) for i in k)
            continue
        own = [v[a] for v in kids]
        top = max(own) - TOL
        near = [j for j in range(m) if own[j] >= top]
        c = near[0]
        choice[x] = c
        values[x] = kids[c]
        tie[x] = len(near) > 1 or any(tie[f: f + m])
    arrays.memo[("backward-induction", node)] = found = (values, choice, tie)
    return found


def spe_outcomes(arrays: TreeArrays, node: int, values: list[tuple[float, ...]]) -> list[tuple[tuple[float, ...], int]]:
    """Every SPE outcome (utilities, endpoint node) of the subgame at ``node``, as
    :func:`_outcomes` defines them, over the array form (children before parents)."""
    agent, first, actions, probabilities, utilities = arrays.agent, arrays.first, arrays.actions, arrays.probabilities, arrays.utilities
    outs: dict[int, list] = {}
    for x in reversed(arrays.subtree(node)):
        a = agent[x]
        if a < 0:
            outs[x] = [(utilities[x], x)]
            continue
        f = first[x]
        m = len(actions[x])
        if probabilities[x] is not None:
            for j in range(f, f + m):
                outs.pop(j, None)
            outs[x] = [(values[x], x)]
            continue
        kids = [outs.pop(f + j) for j in range(m)]
        if m == 1:
            outs[x] = kids[0]
            continue
        worst = [min(v[a] for v, _ in o) for o in kids]
        result = []
        for j, o in enumerate(kids):
            rivals = max(w for q, w in enumerate(worst) if q != j) - TOL
            result.extend(e for e in o if e[0][a] >= rivals)
        outs[x] = result
    return outs[node]


def product_induction(arrays: TreeArrays, j: int, local: int) -> tuple[list[np.ndarray], list[np.ndarray | None], list[np.ndarray]]:
    """Backward induction over the subgame of an iteration's tree
    (:class:`~hrcopt.methods.extensive.ProductForm`) at the node of local index ``local`` at
    depth ``j``, vectorised a depth at a time (the subgame holds consecutive nodes at every
    depth below, its leaves a block of rows): per depth d >= j (at index d - j), the value
    of every node of the subgame at that depth (shape (nodes, agents)), the chosen slot at a
    choice depth (None at a chance depth) and whether a tie at the maximum lies at or below
    the node (then :func:`spe_outcomes` lists the equilibria; otherwise the subgame has
    one). The same arithmetic as :func:`backward_induction`, in the same order."""
    form = arrays.product
    depth = len(form.sizes)
    span = math.prod(form.sizes[j:])
    k = len(arrays.agents)
    leaves = form.leaves[local * span: (local + 1) * span]
    values: list = [None] * (depth - j) + [leaves]
    choices: list = [None] * (depth - j)
    ties: list = [None] * (depth - j) + [np.zeros(leaves.shape[0], dtype=bool)]
    for d in range(depth - 1, j - 1, -1):
        m = form.sizes[d]
        below = values[d + 1 - j].reshape(-1, m, k)
        probs = form.chance[d]
        if probs is not None:
            total = np.zeros((below.shape[0], k))
            for a, pa in enumerate(probs):
                total = total + pa * below[:, a, :]
            values[d - j] = total
            ties[d - j] = np.zeros(below.shape[0], dtype=bool)  # a chance node is one outcome: its lottery
            continue
        own = below[:, :, d]
        near = own >= (own.max(axis=1) - TOL)[:, None]
        chosen = near.argmax(axis=1)
        values[d - j] = below[np.arange(below.shape[0]), chosen]
        choices[d - j] = chosen
        ties[d - j] = (near.sum(axis=1) > 1) | ties[d + 1 - j].reshape(-1, m).any(axis=1)
    return values, choices, ties


def _product_solution(name: str, arrays: TreeArrays, j: int, local: int) -> Solution:
    form = arrays.product
    node = form.levels[j].start + local
    values, choices, ties = product_induction(arrays, j, local)
    depth = len(form.sizes)
    agents, history = arrays.agents, arrays.history
    d, i, count = j, 0, 1  # i: the plan's node among the subgame's count nodes at depth d
    while d < depth and choices[d - j] is not None:
        i = i * form.sizes[d] + int(choices[d - j][i])
        count *= form.sizes[d]
        d += 1
    profile = ActionProfile(agents, history[form.levels[d].start + local * count + i]) if d == depth else None
    if not ties[0][0]:
        alternatives: tuple[ActionProfile, ...] = (profile,) if profile is not None else ()
    else:
        flat, _, _ = backward_induction(arrays, node)
        alternatives = tuple(dict.fromkeys(
            ActionProfile(agents, history[e]) for _, e in spe_outcomes(arrays, node, flat)
            if arrays.agent[e] < 0 and len(history[e]) == len(agents)))
    plan: dict[History, str] = {}
    count = 1
    for d in range(j, depth):
        if choices[d - j] is not None:
            start, names = form.levels[d].start + local * count, arrays.actions[form.levels[d].start]
            for x, c in enumerate(choices[d - j].tolist(), start):
                plan[history[x]] = names[c]
        count *= form.sizes[d]
    return Solution(name, profile, tuple(float(v) for v in values[0][0]), alternatives, plan)


#: The subgames of an iteration's tree with more nodes than this are solved a depth at a time
#: with numpy (:func:`product_induction`); a smaller tree's node by node
#: (:func:`backward_induction`), which costs less than numpy's call overhead.
VECTORISE_ABOVE = 150


def _spe_solution(name: str, arrays: TreeArrays, node: int) -> Solution:
    form = arrays.product
    if form is not None and arrays.n_nodes > VECTORISE_ABOVE:
        j = next(d for d, level in enumerate(form.levels) if node in level)
        return _product_solution(name, arrays, j, node - form.levels[j].start)
    values, choice, tie = backward_induction(arrays, node)
    agent, first, probabilities, history = arrays.agent, arrays.first, arrays.probabilities, arrays.history
    n_agents = len(arrays.agents)
    x = node
    while agent[x] >= 0 and probabilities[x] is None:
        x = first[x] + choice[x]
    agents = arrays.agents
    profile = ActionProfile(agents, history[x]) if agent[x] < 0 and len(history[x]) == n_agents else None
    if not tie[node]:
        alternatives: tuple[ActionProfile, ...] = (profile,) if profile is not None else ()
    else:
        alternatives = tuple(dict.fromkeys(
            ActionProfile(agents, history[e]) for _, e in spe_outcomes(arrays, node, values)
            if agent[e] < 0 and len(history[e]) == n_agents))
    actions = arrays.actions
    nodes = range(arrays.n_nodes) if node == 0 else arrays.subtree(node)
    plan = {history[y]: actions[y][choice[y]] for y in nodes if choice[y] >= 0}
    return Solution(name, profile, tuple(float(v) for v in values[node]), alternatives, plan)


# -- a new decision on a small tree, from the iteration ----------------------------------------
class _Subgame:
    """What the subgame-perfect decision on a small iteration tree (at most
    :data:`~hrcopt.core.utility.PLAIN_PYTHON_PROFILES` profiles, agents acting in sequence)
    after the ``given`` actions needs, per shape of the iteration (its agents' names and
    actions and its constraint, :attr:`Iteration.shape`) and given actions: the iteration's
    profile table (Table 2's G of every profile, checked in every call), the subgame's
    ``leaves`` (the profiles that begin with the given actions: positions in the table), the
    depth ``start`` it starts at and its decision nodes, one (depth, index among the
    subgame's nodes at that depth, history) each, in the order the tree's plan lists them
    (level order from the root, depth-first in a subgame below it:
    :meth:`~hrcopt.methods.extensive.TreeArrays.subtree`)."""

    __slots__ = ("table", "start", "leaves", "nodes")

    def __init__(self, table: ProfileTable, prefix: tuple[str, ...]) -> None:
        self.table = table
        self.start = start = len(prefix)
        sets = table.action_sets
        local = 0
        for d, a in enumerate(prefix):
            local = local * len(sets[d]) + sets[d].index(a)
        span = math.prod([len(a) for a in sets[start:]])
        self.leaves = range(local * span, (local + 1) * span)
        nodes: list[tuple[int, int, tuple[str, ...]]] = []
        if start == 0:
            level: list[tuple[str, ...]] = [()]
            for d in range(len(sets) - 1):
                nodes.extend((d, i, h) for i, h in enumerate(level))
                level = [h + (a,) for h in level for a in sets[d]]
            nodes.extend((len(sets) - 1, i, h) for i, h in enumerate(level))  # the last agent's nodes (the leaves' histories unneeded)
        else:
            def visit(d: int, i: int, h: tuple[str, ...]) -> None:
                if d == len(sets):
                    return
                nodes.append((d, i, h))
                for a, name in enumerate(sets[d]):
                    visit(d + 1, i * len(sets[d]) + a, h + (name,))

            visit(start, 0, prefix)
        self.nodes = tuple(nodes)

    def solution(self, choices: list, utilities: tuple[float, ...]) -> Solution:
        """The :class:`Solution` of the subgame solved by backward induction: ``choices[d]`` the
        choice at each node of depth d (None at a chance node's depth), ``utilities`` the root's
        values; the outcome the chosen actions lead to (None below a chance node) and the plan
        of every decision node, as the tree's solve gives them."""
        sets = self.table.action_sets
        i = 0
        for d in range(self.start, len(sets)):
            if choices[d] is None:
                profile = None
                break
            i = i * len(sets[d]) + choices[d][i]
        else:
            profile = self.table.profiles[self.leaves.start + i]
        plan = {h: sets[d][choices[d][x]] for d, x, h in self.nodes if choices[d] is not None}
        return Solution.of(SubgamePerfect.name, profile, utilities, (profile,) if profile is not None else (), plan)


_GENERAL = object()  # a subgame the tree is built for (a large tree, or given actions that are not on the path)


def _subgame(iteration: Iteration, given: tuple[tuple[str, str], ...]) -> _Subgame | object:
    names, sets = iteration.agent_names, [a.action_names for a in iteration.agents]
    if math.prod([len(a) for a in sets]) <= PLAIN_PYTHON_PROFILES and all(name in names for name, _ in given):
        seen = dict(given)
        d = 0
        while d < len(sets) and seen.get(names[d]) in sets[d]:
            d += 1
        if d == len(seen):  # every given action is one of the first d agents' (the path from the root)
            return _Subgame(ProfileTable.of(iteration), tuple([seen[name] for name in names[:d]]))
    return _GENERAL


class _Plan:
    """A small subgame's decision compiled for one utility function and the rules as they stand
    (:meth:`MetricSet.rules_in`): its :class:`_Subgame` and :meth:`rows`, Eq. 7 of its leaves as
    a function of the iteration (:meth:`UtilityFunction.compiled_rows`, made the second time the
    plan is used: a shape met once, as after :func:`~hrcopt.core.memo.clear_caches`, is decided
    without compiling; None when a rule cannot be compiled: the rules are then asked), valid
    where none of the ``deciders`` (the agents acting in the subgame) is drawn by chance."""

    __slots__ = ("sub", "program", "induction", "deciders", "depths", "utility", "rules", "uses")

    def __init__(self, sub: _Subgame, utility: UtilityFunction, rules: tuple[tuple[float, object], ...]) -> None:
        self.sub = sub
        self.utility, self.rules, self.uses = utility, rules, 0
        self.program: Callable[[Iteration], list | None] | None = None
        self.induction: Callable[[list], Solution | None] = self.solve
        self.deciders = sub.table.profiles[0].agents[sub.start:]
        sets = sub.table.action_sets
        # (depth, its number of actions, the reader of its agent's utility), deepest first
        self.depths = tuple((d, len(sets[d]), operator.itemgetter(d)) for d in range(len(sets) - 1, sub.start - 1, -1))

    def rows(self, iteration: Iteration) -> list[tuple[float, ...]] | None:
        """The compiled Eq. 7 of the subgame's leaves in ``iteration`` (None: compute them
        checked, :meth:`UtilityFunction.checked_rows`)."""
        program = self.program
        if program is None:
            self.uses += 1
            if self.uses != 2:
                return None
            program = self.utility.compiled_rows(self.sub.table, self.rules, self.sub.leaves)
            if program is None:
                return None
            self.program, self.induction = program, self._written_induction()
        return program(iteration)

    def _written_induction(self) -> Callable[[list], Solution | None]:
        """:meth:`solve` written out for this subgame (:mod:`hrcopt.core.generated`): a
        statement per node, deepest first, the same comparisons in the same order, then the
        outcome and the plan of :meth:`_Subgame.solution`. Made with :meth:`rows`' compiled
        Eq. 7, when the plan is used a second time."""
        sub = self.sub
        sets = sub.table.action_sets
        level = [f"u{j}" for j in range(len(sub.leaves))]  # the values at the nodes of a depth, deepest first
        lines = ["def solve(values):", f"    {', '.join(level)}, = values"]
        choice: dict[tuple[int, int], str] = {}  # (depth, node) -> the index of the action chosen there
        for d, m, _ in self.depths:
            above = []
            for x in range(len(level) // m):
                below, node = level[x * m:(x + 1) * m], f"n{d}_{x}"
                if m == 1:
                    choice[d, x] = "0"
                    lines.append(f"    {node} = {below[0]}")
                else:
                    choice[d, x] = c = f"c{d}_{x}"
                    lines += [f"    own = ({', '.join(f'{v}[{d}]' for v in below)},)", "    ranked = sorted(own)", "    best = ranked[-1]",
                              "    if ranked[-2] >= best - TOL:", "        return None", f"    {c} = own.index(best)",
                              f"    {node} = ({', '.join(below)},)[{c}]"]
                above.append(node)
            level = above
        lines.append("    i = 0")
        nodes = 1
        for d in range(sub.start, len(sets)):
            if len(sets[d]) > 1:
                lines.append(f"    i = i * {len(sets[d])} + ({', '.join(choice[d, x] for x in range(nodes))},)[i]")
            nodes *= len(sets[d])
        plan = ", ".join(f"H{j}: A{d}[{choice[d, x]}]" for j, (d, x, _) in enumerate(sub.nodes))
        lines += [f"    profile = PROFILES[{sub.leaves.start} + i]",
                  f"    return solution(NAME, profile, {level[0]}, (profile,), {{{plan}}})"]
        namespace = {"TOL": TOL, "PROFILES": sub.table.profiles, "NAME": SubgamePerfect.name, "solution": Solution.of,
                     **{f"A{d}": names for d, names in enumerate(sets)}, **{f"H{j}": h for j, (_, _, h) in enumerate(sub.nodes)}}
        return generated.function("solve", lines, namespace)

    def solve(self, values: list[tuple[float, ...]]) -> Solution | None:
        """Backward induction over the leaves' ``values`` of a subgame without a chance node
        (:func:`small_tree_solution` solves one with chance nodes; a tie sends the decision to
        the tree: None), :func:`backward_induction`'s choices. The
        acting agent's first action within TOL of its best is the best one itself unless
        another is within TOL too (the second best of the sorted utilities): a tie."""
        choices: list = [None] * (len(self.depths) + self.sub.start)
        for d, m, own_of in self.depths:
            if m == 1:
                choices[d] = [0] * len(values)
                continue
            chosen, above = [], []
            for x in range(0, len(values), m):
                own = list(map(own_of, values[x: x + m]))
                ranked = sorted(own)
                best = ranked[-1]
                if ranked[-2] >= best - TOL:
                    return None
                c = own.index(best)
                chosen.append(c)
                above.append(values[x + c])
            choices[d], values = chosen, above
        return self.sub.solution(choices, values[0])


#: The plans made so far, per (iteration shape, given actions, utility function, rules by value): a
#: :class:`_Plan`, or ``_GENERAL`` for a subgame the tree is built for.
_PLANS = BoundedCache(1024)


def _plan(iteration: Iteration, given: tuple[tuple[str, str], ...], utility: UtilityFunction,
          rules: tuple[tuple[float, object], ...]) -> _Plan | object:
    key = (iteration.shape, given, utility, rules)
    try:
        found = _PLANS.get(key)
    except TypeError:  # a rule that cannot be hashed (a snapshot: see WeightedReward) keys by its contents
        key = (*key[:-1], tuple([(w, value_key(r)) for w, r in rules]))
        found = _PLANS.get(key)
    if found is None:
        sub = _subgame(iteration, given)
        found = _PLANS.put(key, _Plan(sub, utility, rules) if isinstance(sub, _Subgame) else _GENERAL)
    return found


def small_tree_solution(iteration: Iteration, metrics: MetricSet, utility: UtilityFunction,
                        given: Mapping[str, str] | None) -> Solution | None:
    """The subgame-perfect solution of the iteration's PIEF tree after the ``given`` actions
    (Sec. 4.2), ``SubgamePerfect().solve(ExtensiveForm().build(iteration, metrics, utility),
    given)``, without the tree: the utilities f_u (Eq. 7) of the subgame's leaves only
    (:meth:`~hrcopt.core.utility.UtilityFunction.checked_rows`), then backward induction a
    depth at a time over them (the acting agent's first maximising action, Eq. 9; a chance
    node's expectation), with :func:`backward_induction`'s arithmetic in its order. Per shape,
    given actions, utility function and rules (:class:`_Plan`), met a second time, Eq. 7 is
    compiled from the rules' ``duration_rewards`` (:meth:`UtilityFunction.compiled_rows`), so
    that what a new iteration costs (new durations, a new human model) is a few arithmetic
    operations per leaf and the induction. None, and the tree is built,
    for a tree of more than :data:`~hrcopt.core.utility.PLAIN_PYTHON_PROFILES` profiles, for
    agents acting at once, for ``given`` actions that are not on the path from the root (the
    tree's error names them) and for a tie at the maximum in the subgame (its equilibria are
    listed from the tree, :func:`spe_outcomes`)."""
    if iteration.order != "sequential":
        return None
    rules = metrics.rules_in(iteration)
    plan = _plan(iteration, tuple(given.items()) if given else (), utility, rules)
    if plan is _GENERAL:
        return None
    assert isinstance(plan, _Plan)
    behaviour = iteration.behaviour
    sub = plan.sub
    table, start, leaves = sub.table, sub.start, sub.leaves
    if not behaviour or not any(name in behaviour for name in plan.deciders):  # no chance node in the subgame
        program = plan.program  # compiled: called without rows()
        compiled = program(iteration) if program is not None else plan.rows(iteration)
        return plan.induction(compiled) if compiled is not None else plan.solve(utility.checked_rows(iteration, metrics, rules, table, leaves))
    values: list = utility.checked_rows(iteration, metrics, rules, table, leaves)
    sets = table.action_sets
    names = iteration.agent_names
    k = range(len(sets))
    # A tie at a choice node above every chance node of the subgame makes its equilibria several
    # (the tree lists them); one below a chance node does not count (its lottery is one outcome).
    counted = next((d for d in range(start, len(sets)) if behaviour.get(names[d])), len(sets))
    choices: list = [None] * len(sets)
    for d in range(len(sets) - 1, start - 1, -1):
        m = len(sets[d])
        chance = behaviour.get(names[d])
        if chance:
            probs = [float(chance.get(a, 0.0)) for a in sets[d]]
            values = [tuple(sum(p * v[i] for p, v in zip(probs, values[x: x + m])) for i in k) for x in range(0, len(values), m)]
            continue
        chosen, above = [], []
        for x in range(0, len(values), m):
            own = [v[d] for v in values[x: x + m]]
            top = max(own) - TOL
            near = [j for j in range(m) if own[j] >= top]
            if len(near) > 1 and d < counted:
                return None
            c = near[0]
            chosen.append(c)
            above.append(values[x + c])
        choices[d], values = chosen, above
    return sub.solution(choices, values[0])

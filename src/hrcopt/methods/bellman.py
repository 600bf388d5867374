"""The Bellman method (Eq. 8): V(s) = max_a ( R(s, a) + gamma * V(s') ).

A tabular Markov decision process: states s, actions a, transition probabilities
``P[a, s, s']``, expected immediate rewards ``R[a, s]`` and absorbing terminal states. The
"max" of Eq. 8 is the dominance strategy choosing the action (Sec. 3). Costs (such as time)
are negative rewards; with gamma = 1 the process must reach a terminal state with
probability 1 under the optimal policy (a stochastic shortest path problem).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcopt.core.memo import BoundedCache, Singleton
from hrcopt.errors import InvalidGameError, InvalidProbabilityError


@dataclass(frozen=True)
class TabularMDP:
    """``transitions[a, s, s']``, ``rewards[a, s]``, ``terminal[s]`` (absorbing, value 0),
    ``available[a, s]`` (which actions may be taken in s; all by default) and ``gamma``."""

    transitions: np.ndarray
    rewards: np.ndarray
    terminal: np.ndarray
    gamma: float = 1.0
    available: np.ndarray | None = None

    def __post_init__(self) -> None:
        n_a, n_s, n_s2 = self.transitions.shape
        if n_s != n_s2 or self.rewards.shape != (n_a, n_s) or self.terminal.shape != (n_s,):
            raise InvalidGameError(
                f"MDP arrays disagree: transitions {self.transitions.shape}, rewards {self.rewards.shape}, terminal {self.terminal.shape}"
            )
        sums = self.transitions.sum(axis=2)
        mask = self.mask
        if not np.allclose(sums[mask], 1.0, atol=1e-9):
            raise InvalidProbabilityError("each row P[a, s, :] of an available action must sum to 1")
        if not 0.0 < self.gamma <= 1.0:
            raise InvalidGameError(f"discount factor gamma must be in (0, 1], got {self.gamma!r}")
        if not np.all(mask[:, ~self.terminal].any(axis=0)):
            raise InvalidGameError("every non-terminal state needs at least one available action")

    @property
    def mask(self) -> np.ndarray:
        if self.available is None:
            return np.ones(self.rewards.shape, dtype=bool)
        return self.available.astype(bool)


def q_values(mdp: TabularMDP, values: np.ndarray) -> np.ndarray:
    """Q(s, a) = R(s, a) + gamma * sum_s' P(s' | s, a) V(s'), as an array [a, s]; unavailable
    actions get -inf."""
    q = mdp.rewards + mdp.gamma * mdp.transitions @ values
    return np.where(mdp.mask, q, -np.inf)


def value_iteration(mdp: TabularMDP, tol: float = 1e-10, max_iterations: int = 1_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Iterate Eq. 8 until the largest change is below ``tol``; return (V, greedy policy).
    Ties in the max are broken by the lowest action index."""
    values = np.zeros(mdp.terminal.shape)
    for _ in range(max_iterations):
        new = q_values(mdp, values).max(axis=0)
        new[mdp.terminal] = 0.0
        if np.max(np.abs(new - values)) < tol:
            values = new
            break
        values = new
    else:
        raise InvalidGameError(f"value iteration did not converge to {tol:g} in {max_iterations} sweeps")
    q = q_values(mdp, values)
    policy = np.argmax(q >= q.max(axis=0, keepdims=True) - 1e-9 * np.maximum(1.0, np.abs(q.max(axis=0))), axis=0)
    return values, policy


def policy_evaluation(mdp: TabularMDP, policy: np.ndarray) -> np.ndarray:
    """V of a deterministic policy (an action index per state), exactly, by the linear system
    (I - gamma P_pi) V = R_pi on the non-terminal states."""
    states = np.arange(mdp.terminal.size)
    p = mdp.transitions[policy, states, :]
    r = mdp.rewards[policy, states]
    live = ~mdp.terminal
    a = np.eye(live.sum()) - mdp.gamma * p[np.ix_(live, live)]
    values = np.zeros(states.size)
    try:
        values[live] = np.linalg.solve(a, r[live])
    except np.linalg.LinAlgError:
        raise InvalidGameError("this policy never reaches a terminal state from some state (its value is unbounded)") from None
    return values


@dataclass(frozen=True)
class QLearningResult:
    """What :func:`q_learning` learned: ``q[a, s]`` (the same layout as :func:`q_values`), the
    greedy ``policy[s]`` (the max of Eq. 8, ties to the lowest action index), and per episode
    the undiscounted ``returns`` and the number of ``steps`` (the learning curve)."""

    q: np.ndarray
    policy: np.ndarray
    returns: np.ndarray
    steps: np.ndarray
    visits: np.ndarray


def _schedule(value: float | tuple[float, float], what: str) -> tuple[float, float]:
    start, end = (value, value) if isinstance(value, (int, float)) else tuple(value)
    for v in (start, end):
        if not 0.0 <= float(v) <= 1.0:
            raise InvalidProbabilityError(f"{what} must be in [0, 1] (or a (start, end) pair of them), got {value!r}")
    return float(start), float(end)


def q_learning(
    env_step,
    env_reset,
    n_states: int,
    n_actions: int,
    *,
    episodes: int,
    rng: np.random.Generator,
    gamma: float = 1.0,
    learning_rate: float = 0.5,
    learning_rate_decay: float = 0.6,
    epsilon: float | tuple[float, float] = (1.0, 0.05),
    max_steps: int = 1000,
    initial_q: float | np.ndarray = 0.0,
    available: np.ndarray | None = None,
) -> QLearningResult:
    """Tabular Q-learning (Watkins), the sample-based form of Eq. 8:

        Q(s, a) <- Q(s, a) + alpha * ( r + gamma * max_a' Q(s', a') - Q(s, a) ),

    with Q(s', .) = 0 when s' ends the episode. The robot tries an action, observes the reward
    and the next state (trial and error, Sec. 3) and never sees the transition model.

    ``env_reset(rng) -> s`` starts an episode; ``env_step(a, rng) -> (s', r, done)`` applies
    action ``a`` to the environment's current state. States and actions are indices in
    ``range(n_states)`` and ``range(n_actions)``. Exploration is epsilon-greedy, epsilon going
    linearly from ``epsilon[0]`` (first episode) to ``epsilon[1]`` (last). The step size of a
    pair visited n times is ``learning_rate / n ** learning_rate_decay`` (decay in [0.5, 1]
    meets the Robbins-Monro conditions; 0 keeps it constant). ``available[a, s]`` restricts
    the actions as in :class:`TabularMDP`. Every random draw uses ``rng``.
    """
    if not isinstance(rng, np.random.Generator):
        raise InvalidGameError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    for name, value in (("n_states", n_states), ("n_actions", n_actions), ("episodes", episodes), ("max_steps", max_steps)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidGameError(f"{name} must be a positive integer, got {value!r}")
    if not 0.0 < gamma <= 1.0:
        raise InvalidGameError(f"discount factor gamma must be in (0, 1], got {gamma!r}")
    if not 0.0 < learning_rate <= 1.0:
        raise InvalidProbabilityError(f"learning_rate must be in (0, 1], got {learning_rate!r}")
    if not 0.0 <= learning_rate_decay <= 1.0:
        raise InvalidGameError(f"learning_rate_decay must be in [0, 1], got {learning_rate_decay!r}")
    eps_start, eps_end = _schedule(epsilon, "epsilon")
    mask = np.ones((n_actions, n_states), dtype=bool) if available is None else np.asarray(available, dtype=bool)
    if mask.shape != (n_actions, n_states) or not mask.any(axis=0).all():
        raise InvalidGameError(f"available must be a boolean [n_actions, n_states] array with an action in every state, got shape {mask.shape}")
    # q is stored [s, a] while learning (row access), returned [a, s].
    q = np.where(mask.T, np.broadcast_to(np.asarray(initial_q, dtype=float), (n_actions, n_states)).T, -np.inf)
    visits = np.zeros((n_states, n_actions), dtype=np.int64)
    returns = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    choices = [np.flatnonzero(mask[:, s]) for s in range(n_states)]
    for episode in range(episodes):
        eps = eps_start + (eps_end - eps_start) * (episode / max(1, episodes - 1))
        s = int(env_reset(rng))
        total = 0.0
        for t in range(max_steps):
            if rng.random() < eps:
                a = int(choices[s][rng.integers(len(choices[s]))])
            else:
                a = int(np.argmax(q[s]))
            s2, r, done = env_step(a, rng)
            s2 = int(s2)
            visits[s, a] += 1
            alpha = learning_rate / visits[s, a] ** learning_rate_decay
            target = r if done else r + gamma * q[s2].max()
            q[s, a] += alpha * (target - q[s, a])
            total += r
            s = s2
            if done:
                break
        returns[episode] = total
        steps[episode] = t + 1
    q_as = q.T.copy()
    return QLearningResult(q_as, np.argmax(q_as, axis=0), returns, steps, visits.T.copy())


def policy_iteration(mdp: TabularMDP, policy: np.ndarray, tol: float = 1e-9, max_iterations: int = 10_000,
                     accept=None) -> tuple[np.ndarray, np.ndarray, int]:  # noqa: ANN001 - accept: policy -> bool
    """Howard's policy iteration on Eq. 8 from a deterministic ``policy``: evaluate it exactly
    (:func:`policy_evaluation`), then switch every non-terminal state whose greedy action beats
    the current one by more than ``tol`` (relative, ``tol * max(1, |V|)``) to it, until no state
    improves. ``accept(candidate)``, when given, may refuse an improvement step (the iteration
    then stops there: e.g. to keep only policies that reach a terminal state).
    Returns (V, policy, number of improvement steps)."""
    states = np.arange(mdp.terminal.size)
    live = ~mdp.terminal
    values = policy_evaluation(mdp, policy)
    for step in range(max_iterations):
        q = q_values(mdp, values)
        best = q.max(axis=0)
        better = (best > q[policy, states] + tol * np.maximum(1.0, np.abs(best))) & live
        if not better.any():
            return values, policy, step
        candidate = np.where(better, q.argmax(axis=0), policy)
        if accept is not None and not accept(candidate):
            return values, policy, step
        policy, values = candidate, policy_evaluation(mdp, candidate)
    raise InvalidGameError(f"policy iteration did not settle in {max_iterations} steps")


# ---------------------------------------------------------------------------------------------
# Eq. 8 over a whole task: the robot plans every iteration's decisions, the humans are chance.


@dataclass(frozen=True, eq=False)
class TaskPlan:
    """The Bellman method's answer on a tabulated task: ``values[s]`` the expected cost to
    complete the task from state s (``inf`` where it cannot be completed), ``policy[n]`` the
    slot chosen at every decision node, the Bellman ``residual`` that certifies it (relative,
    on the unperturbed costs) and the number of policy evaluations."""

    table: Any
    values: np.ndarray
    policy: np.ndarray
    residual: float
    evaluations: int

    @property
    def expected_cost(self) -> float:
        return float(self.values[0])


def node_values(table, p: np.ndarray, cost: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """Backward induction over every state's iteration tree at once, for Q problems at once
    (``p`` [Q, nodes, width], ``values`` [Q, S]; one problem: Q = 1): a leaf is worth its cost
    plus the value of the state it leads to, a chance node the expectation of its children, a
    decision node the minimum (Eq. 8 with costs). Returns (value per node [Q, nodes], child
    values per node and slot [Q, nodes, width], +inf where there is no child)."""
    from hrcopt.methods.tabular import CHANCE, DECISION, LEAF

    Q = values.shape[0]
    v_ext = np.concatenate([values, np.zeros((Q, 1))], axis=1)
    node = np.zeros((Q, table.n_nodes))
    leaves = table.leaves
    node[:, leaves] = cost[leaves] + v_ext[:, table.next_state[leaves]]
    kids = np.full((Q, *table.children.shape), np.inf)
    for d in range(table.max_depth - 1, -1, -1):
        at = np.flatnonzero((table.depth == d) & (table.kind != LEAF))
        if at.size == 0:
            continue
        ch = table.children[at]
        ok = ch >= 0
        vals = np.where(ok, node[:, np.where(ok, ch, 0)], np.inf)
        kids[:, at] = vals
        pa = p[:, at]
        with np.errstate(invalid="ignore"):
            expectation = np.where(pa > 0, pa * np.where(ok, vals, 0.0), 0.0).sum(axis=2)
            infinite = np.any((pa > 0) & ~np.isfinite(vals), axis=2)
        expectation = np.where(infinite, np.inf, expectation)
        decision = table.kind[at] == DECISION
        node[:, at] = np.where(table.kind[at] == CHANCE, expectation, np.where(decision, vals.min(axis=2), expectation))
    return node, kids


def _can_complete(table, p: np.ndarray, good: np.ndarray, policy: np.ndarray | None) -> np.ndarray:  # noqa: ANN001
    """Per problem and node [Q, nodes]: whether, from it, the iteration can end in a ``good``
    state (or completion; ``good`` [Q, S + 1]), the humans' actions with positive probability
    and the robot's by ``policy`` [Q, nodes] (any, when None)."""
    from hrcopt.methods.tabular import CHANCE, LEAF

    Q = good.shape[0]
    node_good = np.zeros((Q, table.n_nodes), dtype=bool)
    leaves = table.leaves
    node_good[:, leaves] = good[:, table.next_state[leaves]]
    for d in range(table.max_depth - 1, -1, -1):
        at = np.flatnonzero((table.depth == d) & (table.kind != LEAF))
        ch = table.children[at]
        ok = (ch >= 0) & node_good[:, np.where(ch >= 0, ch, 0)]
        robot = ok.any(axis=2) if policy is None else \
            np.take_along_axis(ok, np.maximum(policy[:, at], 0)[:, :, None], axis=2)[:, :, 0]
        node_good[:, at] = np.where(table.kind[at] == CHANCE, np.any(ok & (p[:, at] > 0), axis=2), robot)
    return node_good


def _completion_layers(table, p: np.ndarray, policy: np.ndarray | None):  # noqa: ANN001, ANN202
    """The states from which the task can be completed, layer by layer (each layer one more
    iteration away from completion): yields (node goodness, good states so far) per layer,
    [Q, nodes] and [Q, S + 1]."""
    S = table.n_states
    good = np.zeros((p.shape[0], S + 1), dtype=bool)
    good[:, S] = True
    while True:
        node_good = _can_complete(table, p, good, policy)
        new = good.copy()
        new[:, :S] |= node_good[:, table.root]
        yield node_good, good
        if np.array_equal(new, good):
            return
        good = new


def completes(table, p: np.ndarray, policy: np.ndarray, live: np.ndarray) -> np.ndarray:  # noqa: ANN001
    """Per problem [Q]: whether, under ``policy``, the task can be completed from every
    ``live`` state (so, the states being finite, it is completed with probability 1: the policy
    is proper)."""
    for node_good, _ in _completion_layers(table, p, policy):
        pass
    return np.all(node_good[:, table.root] | ~live, axis=1)


def evaluate_task_policy(table, p: np.ndarray, policy: np.ndarray, cost: np.ndarray,  # noqa: ANN001
                         live: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact expected cost from every state under a policy, for Q problems at once (the
    linear system of the absorbing Markov chain over the states, Eq. 8 without the max): values
    [Q, S] (inf outside ``live`` [Q, S]) and whether the policy completes the task from every
    live state [Q] (where not, the values are meaningless)."""
    Q, S = live.shape
    ok = completes(table, p, policy, live)
    P, r = table.transition(table.edge_weights(p, policy))
    leaves = table.leaves
    stage = np.zeros((Q, S))
    np.add.at(stage, (slice(None), table.node_state[leaves]), r[:, leaves] * cost[leaves])
    P = P[:, :, :S] * (live[:, :, None] & live[:, None, :])
    A = np.eye(S)[None] - P
    A[~live] = 0.0
    A[:, np.arange(S), np.arange(S)] = np.where(live, A[:, np.arange(S), np.arange(S)], 1.0)
    values = np.linalg.solve(A[ok], np.where(live, stage, 0.0)[ok][..., None])[..., 0] if ok.any() else np.zeros((0, S))
    out = np.full((Q, S), np.inf)
    out[ok] = np.where(live[ok], values, np.inf)
    return out, ok


def completing_policy(table, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """A policy that completes the task with probability 1 from every state where some policy
    can, and the mask of those states, per problem ([Q, nodes], [Q, S]): states are ranked by how
    many iterations they need at least, and every decision node of a state picks a slot from
    which a lower-ranked state (or completion) can follow. It depends on which probabilities
    are positive only: computed once per pattern."""
    ids: dict[bytes, int] = {}  # pattern -> its number, in the order first seen
    inverse = np.array([ids.setdefault(row.tobytes(), len(ids)) for row in np.packbits((p > 0).reshape(p.shape[0], -1), axis=1)],
                       dtype=np.int64).reshape(p.shape[0])
    first = np.unique(inverse, return_index=True)[1]  # each pattern's first problem
    d = table.decisions
    policies = np.full((first.size, table.n_nodes), -1, dtype=np.int64)
    for node_good, good in _completion_layers(table, p[first], None):
        ch = table.children[d]
        ok = (ch >= 0)[None] & node_good[:, np.where(ch >= 0, ch, 0)]
        fresh = ok.any(axis=2) & (policies[:, d] < 0) & ~good[:, table.node_state[d]]
        u, k = np.nonzero(fresh)
        policies[u, d[k]] = np.argmax(ok[u, k], axis=1)
    chosen = policies[:, d]
    policies[:, d] = np.where(chosen < 0, 0, chosen)
    return policies[inverse], node_good[:, table.root][inverse]


def action_costs(table, p: np.ndarray, cost: np.ndarray, values: np.ndarray,  # noqa: ANN001
                 tol: float = 1e-9) -> dict[int, tuple[dict[str, float], list[str]]]:
    """At every decision node n: each legal action's expected cost to complete the task, Q of
    Eq. 8 at the state values ``values`` (one problem: ``p`` [nodes, width], ``values`` [S]),
    and the actions tied for the least, within ``tol`` (relative) of it, in their legal order."""
    kids = node_values(table, p[None], cost, np.asarray(values)[None])[1][0]
    out = {}
    for n in table.decisions:
        costs = {a: float(kids[n, k]) for k, a in enumerate(table.legal[n])}
        best = min(costs.values())
        out[int(n)] = costs, [a for a, c in costs.items() if c <= best + tol * max(1.0, abs(best))]
    return out


def solve_task(table, p: np.ndarray, cost: np.ndarray, tol: float = 1e-9, tie_break: float = 1e-9,  # noqa: ANN001
               max_iterations: int = 1000) -> TaskPlan:
    """The optimal robot on a tabulated task (:func:`solve_tasks` for one problem)."""
    return solve_tasks(table, p[None], cost, tol, tie_break, max_iterations)[0]


def solve_tasks(table, p: np.ndarray, cost: np.ndarray, tol: float = 1e-9, tie_break: float = 1e-9,  # noqa: ANN001
                max_iterations: int = 1000) -> list[TaskPlan]:
    """The optimal robot on a tabulated task for each of Q humans' probabilities ``p`` [Q,
    nodes, width], at once: minimum expected total cost (Eq. 8 with costs, gamma = 1, a
    stochastic shortest path problem) over every policy that completes the task.

    Policy iteration from a policy that completes the task from every state that can be
    completed (:func:`completing_policy`), on the costs plus ``tie_break`` per iteration (so
    that a policy which never completes the task, say a robot's pass answering a 0 s human
    pass forever, costs infinitely much, and ties go to the shorter game); a decision changes
    only when that improves it by more than ``tol`` (relative), and ties go to the first legal
    action. Then policy iteration goes on with the unperturbed costs while a completing policy
    improves, and the certificate: at the policy's exact values V on the unperturbed costs,
    ``max_s (V(s) - backup(V)(s)) / max(1, V(s))``, the ``residual`` (InvalidGameError above
    max(10 tol, 1e-6)). Each problem follows its own iterations, as if solved alone."""
    if not (tie_break >= 0 and tol > 0):
        raise InvalidGameError(f"tol must be > 0 and tie_break >= 0, got tol={tol!r}, tie_break={tie_break!r}")
    Q = p.shape[0]
    policy, live = completing_policy(table, p)
    if not live[:, 0].all():
        raise InvalidGameError("no robot policy completes this task from its initial state (with these humans)")
    perturbed = cost + np.where(table.kind == 2, tie_break, 0.0)
    evaluations = np.zeros(Q, dtype=np.int64)
    d = table.decisions
    in_live = live[:, table.node_state[d]]

    def improve(costs: np.ndarray, policy: np.ndarray, accept: bool) -> tuple[np.ndarray, np.ndarray]:
        values, ok = evaluate_task_policy(table, p, policy, costs, live)
        if not ok.all():
            raise InvalidGameError("this policy never completes the task from some state (its expected cost is unbounded)")
        evaluations[:] += 1
        active = np.arange(Q)
        for _ in range(max_iterations):
            _, kids = node_values(table, p[active], costs, values[active])
            kd = kids[:, d]
            current = np.take_along_axis(kd, policy[active][:, d][:, :, None], axis=2)[:, :, 0]
            best = kd.min(axis=2)
            with np.errstate(invalid="ignore"):  # inf - inf where no action completes the task: no improvement there
                better = (best < current - tol * np.maximum(1.0, np.abs(best))) & in_live[active]
            moving = better.any(axis=1)
            active, better, kd = active[moving], better[moving], kd[moving]
            if active.size == 0:
                return values, policy
            candidate = policy[active].copy()
            rows, cols = np.nonzero(better)
            candidate[rows, d[cols]] = np.argmin(kd[rows, cols], axis=1)
            new_values, ok = evaluate_task_policy(table, p[active], candidate, costs, live[active])
            if not ok.all() and not accept:
                raise InvalidGameError("this policy never completes the task from some state (its expected cost is unbounded)")
            active, candidate, new_values = active[ok], candidate[ok], new_values[ok]
            evaluations[active] += 1
            policy[active], values[active] = candidate, new_values
            if active.size == 0:
                return values, policy
        raise InvalidGameError(f"policy iteration did not settle in {max_iterations} steps")

    _, policy = improve(perturbed, policy, accept=False)
    values, policy = improve(cost, policy, accept=True)
    node, _ = node_values(table, p, cost, values)
    backup = node[:, table.root]
    with np.errstate(invalid="ignore"):
        gap = np.where(live, np.abs(values - backup) / np.maximum(1.0, np.abs(values)), 0.0)
    residual = gap.max(axis=1) if gap.shape[1] else np.zeros(Q)
    limit = max(10 * tol, 1e-6)
    if np.any(residual > limit):
        raise InvalidGameError(f"the optimal policy's Bellman residual {float(residual.max()):.3g} exceeds {limit:g}")
    return [TaskPlan(table, values[q], policy[q], float(residual[q]), int(evaluations[q])) for q in range(Q)]


_PLANS = BoundedCache(256)


def plan_task(task, weights: dict[str, float], behaviour, key: tuple | None = None) -> TaskPlan:  # noqa: ANN001
    """The optimal plan of ``task`` for the objective ``weights`` (metric -> eps) and the
    humans' ``behaviour(state, agent) -> probabilities``, cached per ``key`` when given."""
    from hrcopt.methods.tabular import tabulate

    if key is not None:
        found = _PLANS.get(key)
        if found is not None:
            return found
    table = tabulate(task)
    plan = solve_task(table, table.chance_probabilities(behaviour), table.cost(weights))
    return plan if key is None else _PLANS.put(key, plan)


class BellmanMethod(Singleton):
    """Method M = the Bellman equation over the whole task (Eq. 8, with costs and gamma = 1):
    the robot looks beyond the iteration. The game built for an iteration is its tree (the
    same as the PIEF method's) whose leaves are worth, to every agent (a team sharing the
    metric set's objective), minus the expected total of ``sum_m eps_m M_m`` until the task
    is complete: the iteration's own cost plus the value V of the state it leads to. A
    strategy that maximises (subgame-perfect, dominance: the max of Eq. 8) then picks the
    optimal action.

    The iteration must come from a task state (``iteration.state``); the humans' action
    probabilities are the task's ``behaviour`` models when it has them, else those of the
    iteration (the same i.i.d. human in every state, Sec. 5.4.1). An action that is not
    legal in the state is worth less than any legal one."""

    name = "bellman"
    plans_ahead = True

    def build(self, iteration, metrics, utility):  # noqa: ANN001, ANN201
        from hrcopt.core.profiles import UtilityProfile
        from hrcopt.core.task import Turn
        from hrcopt.methods.extensive import ExtensiveForm
        from hrcopt.metrics import iteration_cost, stage_weights

        state = iteration.state
        if state is None:
            raise InvalidGameError("the Bellman method plans over the whole task: give an iteration played in a task state "
                                   "(State.iteration()), not a stand-alone one")
        task = getattr(state, "task", None)
        if task is None:
            raise InvalidGameError("the Bellman method needs the task of the state (State.task)")
        weights = stage_weights(metrics.weights, f"metric set {metrics.name!r}", task)
        models = dict(getattr(task, "behaviour", {}) or {})
        humans = [a.name for a in iteration.agents if a.kind == "human"]
        missing = [h for h in humans if h not in models and h not in iteration.behaviour]
        if missing:
            raise InvalidGameError(f"the Bellman method needs the behaviour of human {missing[0]!r} (its action probabilities)")

        def behaviour(s, agent):  # noqa: ANN001, ANN202
            if agent.name in models:
                return models[agent.name].action_probabilities(s, agent)
            return iteration.behaviour[agent.name]

        key = (task, tuple(sorted(weights.items())),  # the plan depends on the metric set through its weights only
               tuple((h, tuple(sorted(iteration.behaviour.get(h, {}).items()))) for h in humans if h not in models))
        plan = plan_task(task, weights, behaviour, key)
        values = np.append(plan.values, 0.0)
        index = plan.table.index
        sets = tuple(a.action_names for a in iteration.agents)
        table: dict[tuple[str, ...], tuple[float, ...]] = {}
        worst = np.inf
        for actions in itertools.product(*sets):
            turn = Turn.begin(state)
            legal = True
            for a in actions:
                if turn.over:
                    break
                if a not in turn.legal_actions():
                    legal = False
                    break
                turn = turn.play(a)
            if not legal:
                continue
            after = turn.state
            v = 0.0 if after.complete else float(values[index[after]]) if after in index else np.inf
            u = -(iteration_cost(turn.record(), weights, task) + v)
            worst = min(worst, u)
            table[actions] = (u,) * len(sets)
        floor = (worst - 1.0 - abs(worst)) if np.isfinite(worst) else -1e300
        for actions in itertools.product(*sets):
            table.setdefault(actions, (floor,) * len(sets))
        return ExtensiveForm().tree(iteration, UtilityProfile(iteration.agent_names, sets, table))

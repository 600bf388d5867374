"""The Bellman method (Eq. 8): V(s) = max_a ( R(s, a) + gamma * V(s') ).

A tabular Markov decision process: states s, actions a, transition probabilities
``P[a, s, s']``, expected immediate rewards ``R[a, s]`` and absorbing terminal states. The
"max" of Eq. 8 is the dominance strategy choosing the action (Sec. 3). Costs (such as time)
are negative rewards; with gamma = 1 the process must reach a terminal state with
probability 1 under the optimal policy (a stochastic shortest path problem).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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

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

"""The exact evaluator: total-time moments and the Eq. 17 error ratio without sampling.

Under a :class:`~hrcopt.sim.policy.ReactionPolicy` and a human model (Sec. 5.4.1: i.i.d.
actions with probabilities I1, I2, I3) the board state at the start of each iteration is a
Markov chain on (placed, wrong) with the completed puzzle absorbing. One iteration from state
s with human action h costs t_h[h] if h completes the puzzle (the robot does not act), else
t_h[h] + t_r[r(s, h)], and leads to the state given by :class:`~hrcopt.tasks.assembly.Board`.

* Mean total time m (first-step analysis): m(s) = sum_h P(h) [c(s,h) + m(s')], i.e.
  (I - P) m = r on the transient states.
* Second moment q = E[T^2]: q(s) = sum_h P(h) [c(s,h)^2 + 2 c(s,h) m(s') + q(s')], a second
  linear system with the same matrix; std = sqrt(q - m^2) (the population std of the
  published tables estimates it).
* Error ratio E[N_he / N_ha] (Eq. 17), N_ha the human's actions (= iterations) and N_he its
  b's in a game: not linear in the chain, so it is summed over the number of iterations n.
  Propagating the live mass mu_n(s) and the error moment w_n(s) = E[N_he so far; state s at n],
  the games ending at iteration n add E[N_he; end at n] / n. The sum stops when the live mass
  is below ``tol`` (default 1e-12): since N_he/N_ha <= 1, the truncation error is in [0, tol].

Everything is batched over points (numpy, stacked small matrices), so a whole sweep grid is
evaluated at once (:func:`exact_batch`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.humans import HumanModel
from hrcopt.sim.policy import ReactionPolicy, board_transitions, case_policy, check_cubes
from hrcopt.sim.result import PointResult
from hrcopt.tasks.assembly import Durations

__all__ = ["Chain", "build_chains", "exact_time", "exact_error_ratio", "exact_error_ratio_std", "exact_point", "exact_batch", "DEFAULT_TOL"]

DEFAULT_TOL = 1e-12
MAX_ITERATIONS = 10_000_000


@dataclass(frozen=True)
class Chain:
    """A batch of n Markov chains padded to S transient states; index S is the completed
    puzzle, state 0 (empty board) the start. ``nxt[i, s, h]`` the next state, ``cost[i, s, h]``
    the iteration's time, ``p[i, h]`` the human's action probabilities."""

    nxt: np.ndarray
    cost: np.ndarray
    p: np.ndarray

    @property
    def n(self) -> int:
        return self.nxt.shape[0]

    @property
    def states(self) -> int:
        return self.nxt.shape[1]

    def matrix(self) -> np.ndarray:
        """P[i, s, t] over the S transient states plus the absorbing one (t = S)."""
        s = self.states
        targets = np.arange(s + 1)
        out = np.zeros((self.n, s, s + 1))
        for h in range(3):
            out += (self.nxt[:, :, h, None] == targets) * self.p[:, h, None, None]
        return out


def build_chains(cubes: Sequence[int], durations: Sequence[Durations], models: Sequence[HumanModel],
                 policies: Sequence[ReactionPolicy]) -> Chain:
    """The chains of many (cubes, durations, model, policy) points, padded to the largest puzzle."""
    n = len(models)
    if not (len(cubes) == len(durations) == len(policies) == n) or n == 0:
        raise InvalidGameError("build_chains needs as many cubes, durations, models and policies, at least one each")
    cubes = [check_cubes(c) for c in cubes]
    width = 2 * max(cubes)
    nxt = np.full((n, width, 3), width, dtype=np.int64)
    cost = np.zeros((n, width, 3))
    th = np.array([d.human for d in durations])
    tr = np.array([d.robot for d in durations])
    for k in sorted(set(cubes)):
        idx = np.array([i for i, c in enumerate(cubes) if c == k])
        tables = np.stack([_table(policies[i], k) for i in idx])  # (m, k, 2, 3)
        tables = tables.reshape(len(idx), 2 * k, 3).astype(np.int64)
        bt = board_transitions(k)
        done = bt.done
        sh = np.broadcast_to(bt.after_human[None], tables.shape)  # state after the human
        finished = sh == done
        after = bt.after_robot[np.where(finished, 0, sh), tables]
        step_next = np.where(finished, done, after)
        step_next = np.where(step_next == done, width, step_next)
        t_h = th[idx][:, None, :]
        t_r = np.take_along_axis(tr[idx][:, None, :].repeat(2 * k, axis=1), tables, axis=2)
        nxt[idx, : 2 * k] = step_next
        cost[idx, : 2 * k] = np.where(finished, t_h, t_h + t_r)
    p = np.array([[m.i1, m.i2, m.i3] for m in models])
    p = p / p.sum(axis=1, keepdims=True)
    return Chain(nxt, cost, p)


def _table(policy: ReactionPolicy, cubes: int) -> np.ndarray:
    if not isinstance(policy, ReactionPolicy):
        raise InvalidGameError(f"expected a ReactionPolicy, got {type(policy).__name__}")
    if policy.cubes != cubes:
        policy = policy.with_cubes(cubes)
    return policy.table


def _reachable_and_live(P: np.ndarray) -> np.ndarray:
    """Transient states reachable from state 0; raise if one cannot reach the completed puzzle."""
    n, s, _ = P.shape
    adj = P[:, :, :s] > 0
    reach = np.zeros((n, s), dtype=bool)
    reach[:, 0] = True
    for _ in range(s):
        new = reach | (np.einsum("ns,nst->nt", reach.astype(float), adj.astype(float)) > 0)
        if np.array_equal(new, reach):
            break
        reach = new
    ends = P[:, :, s] > 0
    for _ in range(s):
        new = ends | (np.einsum("nst,nt->ns", adj.astype(float), ends.astype(float)) > 0)
        if np.array_equal(new, ends):
            break
        ends = new
    stuck = reach & ~ends
    if stuck.any():
        i, state = np.argwhere(stuck)[0]
        raise InvalidGameError(
            f"point {int(i)}: from board state (placed={state // 2}, wrong={state % 2}) the policy never completes the "
            "puzzle (its expected time is infinite)"
        )
    return reach


def _moments(chain: Chain, reach: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Exact mean and std of the total time from the empty board, per point. ``reach`` (the
    transient states reachable from the empty board, all of which can finish) is computed and
    checked unless given."""
    P = chain.matrix()
    n, s, _ = P.shape
    if reach is None:
        reach = _reachable_and_live(P)
    A = np.eye(s)[None] - P[:, :, :s]
    A = np.where(reach[:, :, None], A, np.eye(s)[None])
    r = np.einsum("nh,nsh->ns", chain.p, chain.cost)
    r = np.where(reach, r, 0.0)
    mean = np.linalg.solve(A, r[..., None])[..., 0]
    m_ext = np.concatenate([mean, np.zeros((n, 1))], axis=1)
    m_next = np.take_along_axis(m_ext, chain.nxt.reshape(n, -1), axis=1).reshape(chain.nxt.shape)
    q_rhs = np.einsum("nh,nsh->ns", chain.p, chain.cost**2 + 2.0 * chain.cost * m_next)
    q_rhs = np.where(reach, q_rhs, 0.0)
    second = np.linalg.solve(A, q_rhs[..., None])[..., 0]
    var = second[:, 0] - mean[:, 0] ** 2
    scale = np.maximum(1.0, second[:, 0])
    var = np.where(np.abs(var) < 1e-12 * scale, 0.0, var)
    return mean[:, 0], np.sqrt(np.maximum(var, 0.0))


def _error_ratio(chain: Chain, tol: float = DEFAULT_TOL, max_iterations: int = MAX_ITERATIONS,
                 check: bool = True, second_moment: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """E[N_he / N_ha] and E[(N_he / N_ha)^2] per point, summed over the game length until the
    live mass < tol. Tracks the live mass, and the first and second moments of the error count,
    per state: a b iteration maps e to e + 1, so E[(e+1)^2] = E[e^2] + 2 E[e] + P."""
    n, s, _ = chain.nxt.shape
    P = chain.matrix()
    p_b = np.zeros((n, s, s + 1))
    np.put_along_axis(p_b, chain.nxt[:, :, 2:3], chain.p[:, 2, None, None] * np.ones((n, s, 1)), axis=2)
    if check:
        _reachable_and_live(P)
    mass = np.zeros((n, 1, s))
    mass[:, 0, 0] = 1.0
    first = np.zeros((n, 1, s))
    second = np.zeros((n, 1, s))
    ratio = np.zeros(n)
    ratio2 = np.zeros(n)
    live = np.arange(n)
    for step in range(1, max_iterations + 1):
        new_mass = mass @ P
        new_first = first @ P + mass @ p_b
        ratio[live] += new_first[:, 0, s] / step
        if second_moment:
            new_second = second @ P + (2.0 * first + mass) @ p_b
            ratio2[live] += new_second[:, 0, s] / step**2
        else:
            new_second = second
        mass, first, second = new_mass[:, :, :s], new_first[:, :, :s], new_second[:, :, :s]
        if step % 4 == 0:
            running = mass.sum(axis=2)[:, 0] >= tol
            if not running.all():
                live, mass, first, second = live[running], mass[running], first[running], second[running]
                P, p_b = P[running], p_b[running]
                if live.size == 0:
                    return ratio, ratio2
    raise InvalidGameError(f"the error ratio did not converge to {tol:g} within {max_iterations} iterations")


def _default_policy(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None) -> ReactionPolicy:
    return case_policy("C3", cubes, durations, model) if policy is None else policy


def exact_time(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None) -> tuple[float, float]:
    """Exact (mean, std) of the total task time (s) under ``policy`` (default: the C3 robot)."""
    cubes = check_cubes(cubes)
    chain = build_chains([cubes], [durations], [model], [_default_policy(cubes, durations, model, policy)])
    mean, std = _moments(chain)
    return float(mean[0]), float(std[0])


def exact_error_ratio(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None,
                      tol: float = DEFAULT_TOL) -> float:
    """Exact E[N_he / N_ha] per game (Eq. 17's measured error probability) under ``policy``
    (default: the C3 robot). The sum over game lengths stops when the probability that the
    game is still running is below ``tol`` (1e-12): the result is low by at most ``tol``."""
    cubes = check_cubes(cubes)
    chain = build_chains([cubes], [durations], [model], [_default_policy(cubes, durations, model, policy)])
    return float(_error_ratio(chain, tol)[0][0])


def exact_error_ratio_std(cubes: int, durations: Durations, model: HumanModel, policy: ReactionPolicy | None = None,
                          tol: float = DEFAULT_TOL) -> float:
    """The exact population std of the per-game N_he / N_ha (for sampling-error tolerances)."""
    cubes = check_cubes(cubes)
    chain = build_chains([cubes], [durations], [model], [_default_policy(cubes, durations, model, policy)])
    mean, second = _error_ratio(chain, tol)
    return float(np.sqrt(max(second[0] - mean[0] ** 2, 0.0)))


def exact_batch(cubes: Sequence[int], durations: Sequence[Durations], models: Sequence[HumanModel],
                policies: Sequence[ReactionPolicy] | None = None, baselines: Sequence[ReactionPolicy] | None = None,
                games: int | None = None, tol: float = DEFAULT_TOL) -> list[PointResult]:
    """Exact :class:`PointResult` of many points at once (policies default to C3, baselines to C1)."""
    n = len(models)
    cubes = [check_cubes(c) for c in cubes]
    if policies is None:
        policies = [case_policy("C3", c, d, m) for c, d, m in zip(cubes, durations, models)]
    if baselines is None:
        baselines = [case_policy("C1", c, d) for c, d in zip(cubes, durations)]
    everyone = list(policies) + list(baselines)
    chain = build_chains(list(cubes) * 2, list(durations) * 2, list(models) * 2, everyone)
    reach = None
    if all(p.progressive_reactions is not None for p in everyone):
        # b is answered by c everywhere without a wrong cube, so a wrong cube never stays: the
        # reachable states are (placed, 0) for placed < cubes, and each of them can finish
        # (every non-b iteration places a cube)
        width = chain.states
        state = np.arange(width)
        reach = (state[None, :] % 2 == 0) & (state[None, :] // 2 < np.array(cubes * 2)[:, None])
    mean, std = _moments(chain, reach)
    # the error ratio does not depend on the durations except through the policy: evaluate
    # each distinct (cubes, model, policy) once
    keys: dict[tuple, int] = {}
    first_of = []
    which = np.empty(n, dtype=np.int64)
    for i in range(n):
        key = (cubes[i], float(chain.p[i, 0]), float(chain.p[i, 1]), hash(policies[i]), policies[i].table.tobytes())
        if key not in keys:
            keys[key] = len(first_of)
            first_of.append(i)
        which[i] = keys[key]
    rows = np.array(first_of)
    pol = Chain(chain.nxt[rows], chain.cost[rows], chain.p[rows])
    ratio = _error_ratio(pol, tol, check=False, second_moment=False)[0][which]
    return [
        PointResult.from_stats(m.i1, m.i2, games, (mean[i], std[i], None, None), (mean[n + i], std[n + i], None, None), ratio[i])
        for i, m in enumerate(models)
    ]


def exact_point(cubes: int, durations: Durations, model: HumanModel, games: int | None = None,
                policy: ReactionPolicy | None = None, baseline: ReactionPolicy | None = None,
                tol: float = DEFAULT_TOL) -> PointResult:
    """The exact :class:`PointResult` of one point: C3 (or ``policy``) against C1 (or
    ``baseline``); min and max are None."""
    return exact_batch([cubes], [durations], [model], None if policy is None else [policy],
                       None if baseline is None else [baseline], games, tol)[0]

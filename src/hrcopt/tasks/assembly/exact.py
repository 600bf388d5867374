"""The assembly task's specialisation of the exact evaluator (:mod:`hrcopt.sim.exact`) for the
paper's robots, in closed form and vectorised over points.

A "progressive" robot (:attr:`~hrcopt.tasks.assembly.simulation.ReactionPolicy.progressive_reactions`:
C1, C2 and C3) answers b with c, w with g, and g with g or w. A game is then a sequence of
slots, as in the compiled kernel (:mod:`hrcopt.tasks.assembly._kernel`): before each non-b
human action, a Geometric number n of b's (P(n) = I3^n (1 - I3)), each costing t_h,b + t_r,c
and leaving the board as it was; then, from a board of s cubes, with q = I1 / (I1 + I2):

* g (probability q): the human places a cube; if that was the last one the game ends (time
  t_h,g), else the robot answers by its reaction r_g: g places another (t_h,g + t_r,g, s + 2),
  w does not (t_h,g + t_r,w, s + 1);
* w (probability 1 - q): the robot places a cube (t_h,w + t_r,g, s + 1).

Over the boards s = N - 1, ..., 0 (every slot places a cube, so the chain only goes up), first
step analysis gives the mean m(s) and second moment of the total time exactly; the number of
slots K has its distribution by the same recursion, and the error ratio of Eq. 17 is

    E[N_he / N_ha] = sum_k P(K = k) sum_m P(M = m | k) m / (m + k),

M ~ NegativeBinomial(k, 1 - I3) the b's of k slots (N_ha = M + K human actions, N_he = M of
them errors), summed over m until the tail's mass is below ``tol`` (so the result is low by at
most ``tol``, as the generic evaluator's). The tests show it equal to the generic exact
evaluator on the paper's grid.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_I3", "progressive_statistics"]

DEFAULT_TOL = 1e-12


def progressive_statistics(cubes: int, human: np.ndarray, robot: np.ndarray, probabilities: np.ndarray,
                           answer_g: np.ndarray, tol: float = DEFAULT_TOL,
                           error_ratio: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(mean, population std, E[N_he / N_ha]) of the total time of every point b: a puzzle of
    ``cubes`` cubes, durations ``human[b] = (g, w, b)`` and ``robot[b] = (g, w, c)``, the human's
    ``probabilities[b] = (I1, I2, I3)`` and the robot's answer to g, ``answer_g[b]`` (0: g, 1: w);
    the error ratio None unless asked for."""
    human = np.asarray(human, dtype=float).reshape(-1, 3)
    robot = np.asarray(robot, dtype=float).reshape(-1, 3)
    p = np.asarray(probabilities, dtype=float).reshape(-1, 3)
    p = p / p.sum(axis=1, keepdims=True)
    i3 = np.where(p[:, 2] > 1e-12, p[:, 2], 0.0)
    q = p[:, 0] / (1.0 - i3)
    places_two = np.asarray(answer_g) == 0
    t_b = human[:, 2] + robot[:, 2]
    t_w = human[:, 1] + robot[:, 0]
    t_last = human[:, 0]
    t_g = human[:, 0] + np.where(places_two, robot[:, 0], robot[:, 1])
    errors_mean = i3 / (1.0 - i3)  # E[n]
    errors_square = i3 * (1.0 + i3) / (1.0 - i3) ** 2  # E[n^2]
    n = int(cubes)
    points = p.shape[0]
    mean = np.zeros((points, n + 2))  # boards 0..N, and N + 1 standing for N (a g placing two at N - 1 never happens)
    second = np.zeros((points, n + 2))
    for s in range(n - 1, -1, -1):
        if s + 1 == n:
            y_g, after_g = t_last, n
        else:
            y_g, after_g = t_g, None
        m_w, q_w = mean[:, s + 1], second[:, s + 1]
        if after_g is None:
            m_g = np.where(places_two, mean[:, min(s + 2, n)], mean[:, s + 1])
            q_g = np.where(places_two, second[:, min(s + 2, n)], second[:, s + 1])
        else:
            m_g = q_g = np.zeros(points)
        rest = q * (y_g + m_g) + (1 - q) * (t_w + m_w)  # E[Y + T'] of the slot's outcome and what follows
        mean[:, s] = errors_mean * t_b + rest
        rest_square = q * (y_g * y_g + 2 * y_g * m_g + q_g) + (1 - q) * (t_w * t_w + 2 * t_w * m_w + q_w)
        second[:, s] = errors_square * t_b * t_b + 2 * errors_mean * t_b * rest + rest_square
    variance = second[:, 0] - mean[:, 0] ** 2
    variance = np.where(np.abs(variance) < 1e-12 * np.maximum(1.0, second[:, 0]), 0.0, variance)
    ratio = None
    if error_ratio:  # it does not depend on the durations: once per (I1, I2, answer to g)
        seen: dict[tuple, int] = {}  # each distinct key's number, in order of first appearance
        back = np.array([seen.setdefault(key, len(seen)) for key in zip(p[:, 0].tolist(), p[:, 1].tolist(), places_two.tolist())])
        first = np.zeros(len(seen), dtype=np.int64)
        first[back[::-1]] = np.arange(points)[::-1]  # each key's first point
        ratio = _error_ratio(n, q[first], i3[first], places_two[first], tol)[back]
    return mean[:, 0], np.sqrt(np.maximum(variance, 0.0)), ratio


def _error_ratio(n: int, q: np.ndarray, i3: np.ndarray, places_two: np.ndarray, tol: float) -> np.ndarray:
    """E[M / (M + K)] (module docstring), vectorised over points."""
    points = q.size
    # P(K = k): slots to go from board 0 to N
    board = np.zeros((points, n + 1))
    board[:, 0] = 1.0
    slots = np.zeros((points, n + 1))
    for k in range(1, n + 1):
        nxt = np.zeros_like(board)
        for s in range(n):
            mass = board[:, s]
            if s + 1 == n:
                nxt[:, n] += mass
                continue
            two = q * places_two
            nxt[:, s + 2] += mass * two
            nxt[:, s + 1] += mass * (1 - two)
        slots[:, k] = nxt[:, n]
        nxt[:, n] = 0.0
        board = nxt
    ratio = np.zeros(points)
    live = np.flatnonzero(i3 > 0)
    # m up to where the tail of NegBin(N, 1 - I3), the b's of the longest game, is below tol;
    # the points in bands of the same length of sum (so that a point's sum does not depend on
    # the other points computed with it)
    r = i3[live]
    needed = n * r / (1 - r) + 8 * np.sqrt(n * r) / (1 - r) + np.log(tol) / np.log(r) + 2 * n  # mean, spread, r^m < tol
    band = (np.ceil(needed / BAND) * BAND).astype(np.int64)
    for length in np.unique(band):
        group = live[band == length]
        ratio[group] = _ratio_given_slots(n, slots[group], i3[group], int(length), tol)
    return ratio


#: The sums over m are done in lengths that are multiples of this.
BAND = 64
#: The largest I3 the closed form takes (the sum over m grows as 1 / (1 - I3)).
MAX_I3 = 0.98


def _ratio_given_slots(n: int, slots: np.ndarray, r: np.ndarray, m_max: int, tol: float) -> np.ndarray:
    m = np.arange(m_max + 1)
    out = np.zeros(r.size)
    for k in range(1, n + 1):
        pk = slots[:, k]
        if not np.any(pk > 0):
            continue
        # P(M = m | k) = C(m + k - 1, m) (1 - I3)^k I3^m, by the ratio (m + k - 1) I3 / m
        steps = np.empty((r.size, m_max + 1))
        steps[:, 0] = (1 - r) ** k
        steps[:, 1:] = r[:, None] * ((m[1:] + k - 1) / m[1:])[None, :]
        pmf = np.cumprod(steps, axis=1)
        left = float(np.max(1.0 - pmf.sum(axis=1)))
        if left > tol:
            raise ValueError(f"the error ratio's sum over m stopped at m = {m_max} with mass {left:.3g} left")
        out += pk * (pmf * (m / (m + k))[None, :]).sum(axis=1)
    return out

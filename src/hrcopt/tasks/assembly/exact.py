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

:func:`table_statistics` is the task's hook into the generic evaluator
(:meth:`~hrcopt.tasks.assembly.task.AssemblyTask.exact_statistics`, asked by
:func:`hrcopt.sim.exact.evaluate_tables`): it takes the points of a table whose policy array is
progressive and whose humans are i.i.d. per state with I3 <= :data:`MAX_I3`. (Only the exact
evaluator is specialised so: the compiled Monte Carlo kernel is equal to the generic engine in
distribution only, not game by game, so the Monte Carlo choice stays with the caller,
:func:`hrcopt.tasks.assembly.points.simulate_point`.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from hrcopt.core.memo import BoundedCache
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, ROBOT_ACTIONS

__all__ = ["MAX_I3", "progressive_error_ratio", "progressive_iterations", "progressive_statistics", "table_statistics"]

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
    ratio = progressive_error_ratio(n, probabilities, answer_g, tol) if error_ratio else None
    return mean[:, 0], np.sqrt(np.maximum(variance, 0.0)), ratio


def progressive_error_ratio(cubes: int, probabilities: np.ndarray, answer_g: np.ndarray, tol: float = DEFAULT_TOL) -> np.ndarray:
    """E[N_he / N_ha] (Eq. 17) of every point b of :func:`progressive_statistics` (the same
    ``probabilities`` and ``answer_g``). It does not depend on the durations: it is computed
    once per distinct (I1, I2, answer to g), and the ratios of a set of distinct points are
    remembered across calls (by N, ``tol`` and the points' values)."""
    n = int(cubes)
    p = np.asarray(probabilities, dtype=float).reshape(-1, 3)
    p = p / p.sum(axis=1, keepdims=True)
    places_two = np.asarray(answer_g).reshape(-1) == 0
    order = np.lexsort((p[:, 1], p[:, 0], places_two))  # the points sorted by (answer to g, I1, I2)
    starts = np.ones(order.size, dtype=bool)
    starts[1:] = (np.diff(p[order, 0]) != 0) | (np.diff(p[order, 1]) != 0) | (places_two[order][1:] != places_two[order][:-1])
    first = order[starts]  # one point of each distinct (I1, I2, answer to g)
    back = np.empty(order.size, dtype=np.int64)
    back[order] = np.cumsum(starts) - 1
    key = (n, tol, np.column_stack([p[first, :2], places_two[first]]).tobytes())
    values = _RATIOS.get(key)
    if values is None:
        rows = p[first]
        i3 = np.where(rows[:, 2] > 1e-12, rows[:, 2], 0.0)
        values = _error_ratio(n, rows[:, 0] / (1.0 - i3), i3, places_two[first], tol)
        values.setflags(write=False)
        _RATIOS.put(key, values)
    return values[back]


def progressive_iterations(cubes: int, probabilities: np.ndarray, answer_g: np.ndarray) -> np.ndarray:
    """E[N_ha], the expected number of iterations (one human action each) of every point b of
    :func:`progressive_statistics`: the slots K from board 0 to N (module docstring), each
    after I3 / (1 - I3) b's on average, so E[K] / (1 - I3)."""
    n = int(cubes)
    p = np.asarray(probabilities, dtype=float).reshape(-1, 3)
    p = p / p.sum(axis=1, keepdims=True)
    i3 = np.where(p[:, 2] > 1e-12, p[:, 2], 0.0)
    q = p[:, 0] / (1.0 - i3)
    places_two = np.asarray(answer_g).reshape(-1) == 0
    slots = np.zeros((p.shape[0], n + 1))  # E[K] from each board
    for s in range(n - 1, -1, -1):
        after_g = 0.0 if s + 1 == n else np.where(places_two, slots[:, min(s + 2, n)], slots[:, s + 1])
        slots[:, s] = 1.0 + q * after_g + (1.0 - q) * slots[:, s + 1]
    return slots[:, 0] / (1.0 - i3)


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


#: The error ratios computed, by (N, tol, the distinct points' (I1, I2, answer to g)) (a point's
#: ratio does not depend on the points computed with it).
_RATIOS = BoundedCache(4096)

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


class _Layout(NamedTuple):
    """The array form of a table as the closed form reads it: ``key`` equal for tables of one
    structure (their points are checked together), ``cubes`` the puzzle's size, the chance
    nodes (``chances``), the decision nodes of the boards without a wrong cube (``nodes``),
    the human's action before each (``human``, an index in HUMAN_ACTIONS), the robot action of
    each of their slots (``actions``, an index in ROBOT_ACTIONS, -1 past the legal ones), and
    the chance nodes' slots of g, w, b (``order``)."""

    key: tuple
    cubes: int
    chances: np.ndarray
    nodes: np.ndarray
    human: np.ndarray
    actions: np.ndarray
    order: np.ndarray


def _layout(table: Any) -> _Layout | None:
    """The table's :class:`_Layout` (cached on it, as its cached properties); None unless one
    human then one robot act in each iteration (not a team's task) and every chance node
    offers the human's g, w, b in one order."""
    cache = table.__dict__
    if "_progressive_layout" not in cache:
        legal = {table.legal[n] for n in table.chances}
        layout = None
        pair = [a.kind for a in table.task.agents] == ["human", "robot"]
        if pair and len(legal) == 1 and set(HUMAN_ACTIONS) <= set(next(iter(legal))):
            order = next(iter(legal))
            nodes = np.array([n for n in table.decisions if not table.state_of(n).wrong], dtype=np.int64)
            human = np.array([HUMAN_ACTIONS.index(table.turns[n].actions[0]) for n in nodes], dtype=np.int64)
            actions = np.full((nodes.size, table.children.shape[1]), -1, dtype=np.int64)
            for j, n in enumerate(nodes):
                actions[j, : len(table.legal[n])] = [ROBOT_ACTIONS.index(a) for a in table.legal[n]]
            chances = np.asarray(table.chances, dtype=np.int64)
            key = (table.task.cubes, table.children.shape, order, chances.tobytes(), nodes.tobytes(), human.tobytes(), actions.tobytes())
            layout = _Layout(key, table.task.cubes, chances, nodes, human, actions,
                             np.array([order.index(a) for a in HUMAN_ACTIONS], dtype=np.int64))
        cache["_progressive_layout"] = layout
    return cache["_progressive_layout"]


def table_statistics(jobs: Sequence[tuple[Any, np.ndarray, np.ndarray]], error_ratio: Sequence[bool],
                     tol: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None]:
    """The closed form on assembly tasks' tables (the hook of
    :func:`hrcopt.sim.exact.evaluate_tables`): per job ``(table, p, policies)``, ``(points,
    mean, std, iterations, ratios)`` of the points b whose policy ``policies[b]`` is
    progressive on the array (at every board without a wrong cube: b answered by c, w by g, g
    by one action, g or w, shared by every board) and whose chance probabilities ``p[b]`` are
    one (I1, I2, I3) at every chance node with I3 <= MAX_I3; None if there is none;
    ``ratios`` None where ``error_ratio[j]`` is false. The points of the jobs whose tables have
    one structure (one puzzle size) are checked and computed together, in one call of
    :func:`progressive_statistics`, :func:`progressive_iterations` and
    :func:`progressive_error_ratio` each."""
    out: list[tuple | None] = [None] * len(jobs)
    groups: dict[tuple, tuple[_Layout, list[int]]] = {}
    for j, (table, _, _) in enumerate(jobs):
        found = _layout(table)
        if found is not None:
            groups.setdefault(found.key, (found, []))[1].append(j)
    for layout, numbers in groups.values():
        sizes = [len(jobs[j][1]) for j in numbers]
        parts: list[np.ndarray] = []
        seen: tuple[np.ndarray, np.ndarray] | None = None
        for j in numbers:  # the chance nodes' probabilities (sliced once for jobs that share one array: a robot and its baseline)
            if seen is None or jobs[j][1] is not seen[0]:
                seen = (jobs[j][1], jobs[j][1][:, layout.chances])
            parts.append(seen[1])
        rows = np.concatenate(parts)
        chosen = np.concatenate([jobs[j][2][:, layout.nodes] for j in numbers])  # the slots at the boards without a wrong cube
        points, probabilities, answer_g = _progressive_points(layout, rows, chosen)
        k = points.size
        if k == 0:
            continue
        owner = np.repeat(np.arange(len(numbers)), sizes)[points]  # each point's job (increasing)
        durations = [jobs[j][0].task.durations for j in numbers]
        human = np.array([d.human for d in durations], dtype=float)[owner]
        robot = np.array([d.robot for d in durations], dtype=float)[owner]
        mean, std, _ = progressive_statistics(layout.cubes, human, robot, probabilities, answer_g, tol, error_ratio=False)
        iterations = progressive_iterations(layout.cubes, probabilities, answer_g)
        asked = np.array([error_ratio[j] for j in numbers], dtype=bool)[owner]
        ratios = np.full(k, np.nan)
        if asked.any():
            ratios[asked] = progressive_error_ratio(layout.cubes, probabilities[asked], answer_g[asked], tol)
        bounds = np.searchsorted(owner, np.arange(len(numbers) + 1)).tolist()
        starts = np.cumsum([0, *sizes]).tolist()
        for m, j in enumerate(numbers):
            lo, hi = bounds[m], bounds[m + 1]
            if hi > lo:
                out[j] = (points[lo:hi] - starts[m], mean[lo:hi], std[lo:hi], iterations[lo:hi], ratios[lo:hi] if error_ratio[j] else None)
    return out


def _progressive_points(layout: _Layout, rows: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points of a stack of jobs on tables of one ``layout`` that the closed form takes
    (:func:`table_statistics`), from their probabilities at the chance nodes (``rows[b, node,
    slot]``) and their policies' slots at the layout's decision nodes (``slots[b, node]``):
    the points, their (I1, I2, I3) and their answers to g (0: g, 1: w)."""
    g, w, c = (ROBOT_ACTIONS.index(a) for a in ("g", "w", "c"))
    width = layout.actions.shape[1]
    chosen = layout.actions.ravel()[np.arange(0, layout.nodes.size * width, width)[None, :] + slots]  # [b, node]: the robot action
    after_g = layout.human == HUMAN_ACTIONS.index("g")
    want = np.where(layout.human == HUMAN_ACTIONS.index("b"), c, g)  # after b: c; after w: g
    if after_g.any():  # after g: the answer at the first board, g or w (a one-cube puzzle has none: its g ends the game)
        answer = chosen[:, np.flatnonzero(after_g)[0]]
        progressive = (chosen == np.where(after_g[None, :], answer[:, None], want[None, :])).all(axis=1) & ((answer == g) | (answer == w))
    else:
        answer = np.full(len(slots), g)
        progressive = (chosen == want[None, :]).all(axis=1)
    first = rows[:, 0][:, layout.order]  # (I1, I2, I3) at the first chance node
    iid = (rows.max(axis=1) == rows.min(axis=1)).all(axis=1)  # the same row at every chance node
    points = np.flatnonzero(progressive & iid & (first[:, 2] <= MAX_I3))
    return points, first[points], np.where(answer[points] == g, 0, 1)

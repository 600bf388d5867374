"""The exact evaluator of any finite task: expected total time, its standard deviation, the
expected totals of the catalogue's additive metrics and the error ratio of Eq. 17, without
sampling.

Under a robot policy and the humans' behaviour the state at the start of each iteration is a
Markov chain with the completed task absorbing (the task in array form,
:class:`~hrcopt.methods.tabular.TaskTable`: the chance nodes of the humans, the policy's
choices, the leaves with their next state and their iteration's moves).

* Mean total time m (first-step analysis): m(s) = sum_leaf P(leaf | s) [c(leaf) + m(s')], i.e.
  (I - P) m = r on the transient states; any additive metric likewise.
* Second moment q = E[T^2]: q(s) = sum_leaf P(leaf | s) [c^2 + 2 c m(s') + q(s')], a second
  linear system with the same matrix; std = sqrt(q - m^2) (the population std of the published
  tables estimates it).
* A metric whose game value is its largest iteration's (a file's ``over_iterations = "max"``),
  M = max_n v(leaf_n): with v_0 < v_1 < ... the values its leaves take, E[M] = v_0 +
  sum_k (v_k - v_{k-1}) P(M >= v_k), and P(M >= v) is the probability that the game reaches a
  leaf of value >= v: the first-step analysis of the chain in which such a leaf ends the game,
  (I - P_{<v}) h = (the mass of the leaves >= v), one solve per value (:func:`_expected_largest`).
* Error ratio E[N_he / N_ha] (Eq. 17), N_ha the human's actions and N_he its errors (moves with
  G < 0) in a game: not linear in the chain, so it is summed over the game's length. When every
  iteration has exactly one human action (the paper's task) N_ha is the number of iterations
  and the live mass and the error moments are propagated iteration by iteration; otherwise the
  chain is extended by the number of human actions so far. The sum stops when the live mass is
  below ``tol`` (default 1e-12): since N_he/N_ha <= 1, the truncation error is in [0, tol].

Everything is batched over points (a stack of human models and policies on one table), and
:func:`evaluate_tables` takes several such batches, each on its own table, at once.

A task may specialise the evaluator (the task protocol's optional hook): if the task's type
has a static method ``exact_statistics(jobs, error_ratio, tol)``, :func:`evaluate_tables`
hands it, when only the total time is asked for, every batch whose task has that same method
in one call: ``jobs`` the ``(table, p, policies)`` of those batches (checked, broadcast),
``error_ratio`` one flag per job. It returns one entry per job: None where it does not apply,
else ``(points, mean, std, iterations, ratios)``: the indices of the points it computed, in
increasing order, and their statistics (``ratios`` None unless the job's flag), equal to this
module's to the precision of the solve. The other points take the generic path. (The
assembly task's closed form for the paper's robots, :mod:`hrcopt.tasks.assembly.exact`.)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from hrcopt.errors import InvalidGameError
from hrcopt.methods.tabular import HUMAN_ACTIONS_MEASURE, TaskTable

__all__ = ["DEFAULT_TOL", "Evaluation", "Evaluations", "error_ratio_moments", "evaluate", "evaluate_batch", "evaluate_tables"]

DEFAULT_TOL = 1e-12
MAX_ITERATIONS = 10_000_000
TIME = "time_to_completion"
ERRORS = "number_of_human_errors"


@dataclass(frozen=True)
class Evaluation:
    """The exact statistics of one (policy, humans) point: mean and population std of the total
    time (s), the expected total of each requested additive metric, the expected number of
    iterations and Eq. 17's E[N_he / N_ha] (None when not computed)."""

    mean: float
    std: float
    measures: dict[str, float] = field(default_factory=dict)
    iterations: float = float("nan")
    error_ratio: float | None = None


@dataclass(frozen=True)
class Evaluations:
    """The exact statistics of a batch of points on one table, as arrays over the points
    (:class:`Evaluation`'s fields, point b at index b); ``error_ratio`` None when not computed."""

    mean: np.ndarray
    std: np.ndarray
    measures: Mapping[str, np.ndarray]
    iterations: np.ndarray
    error_ratio: np.ndarray | None = None

    def points(self) -> list[Evaluation]:
        """One :class:`Evaluation` per point."""
        names = list(self.measures)
        columns = [v.tolist() for v in self.measures.values()]
        ratios = [None] * len(self.mean) if self.error_ratio is None else self.error_ratio.tolist()
        return [Evaluation(m, s, dict(zip(names, values)), k, r)
                for m, s, k, r, *values in zip(self.mean.tolist(), self.std.tolist(), self.iterations.tolist(), ratios, *columns)]


def _batch(table: TaskTable, p: np.ndarray, policies: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(p, dtype=float)
    policies = np.asarray(policies, dtype=np.int64)
    if p.ndim == 2:
        p = p[None]
    if policies.ndim == 1:
        policies = policies[None]
    if p.shape[1:] != table.children.shape:
        raise InvalidGameError(f"chance probabilities must have shape (points, {table.n_nodes}, {table.children.shape[1]}), got {p.shape}")
    if p.shape[0] != policies.shape[0]:
        if p.shape[0] == 1:
            p = np.broadcast_to(p, (policies.shape[0], *p.shape[1:]))
        elif policies.shape[0] == 1:
            policies = np.broadcast_to(policies, (p.shape[0], policies.shape[1]))
        else:
            raise InvalidGameError(f"{p.shape[0]} probability tables for {policies.shape[0]} policies; expected as many")
    if policies.shape[1:] != (table.n_nodes,):
        raise InvalidGameError(f"a policy has one slot per node ({table.n_nodes}), got shape {policies.shape[1:]}")
    chosen = policies[:, table.decisions]
    bad = np.flatnonzero(((chosen < 0) | (chosen >= table.decision_widths)).any(axis=1))
    if bad.size:
        table.check_policy(policies[bad[0]])  # names the node and its legal actions
    return p, policies


def _per_state(table: TaskTable, leaf_values: np.ndarray) -> np.ndarray:
    """sum over each state's leaves of [b, leaf] values -> [b, state]."""
    leaves = table.leaves
    out = np.zeros((leaf_values.shape[0], table.n_states))
    np.add.at(out, (slice(None), table.node_state[leaves]), leaf_values)
    return out


def _transitions(table: TaskTable, reach_leaves: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """P[b, s, s'] (s' over the states and, last, the completed task) from leaf reach values."""
    leaves = table.leaves
    B = reach_leaves.shape[0]
    values = reach_leaves if weight is None else reach_leaves * weight[leaves][None, :]
    P = np.zeros((B, table.n_states, table.n_states + 1))
    np.add.at(P, (slice(None), table.node_state[leaves], table.next_state[leaves]), values)
    return P


def _reachable(P: np.ndarray, start: int = 0) -> np.ndarray:
    """States reachable from state ``start`` (default the first) under each point's chain."""
    B, S, _ = P.shape
    adj = P[:, :, :S] > 0
    reach = np.zeros((B, S), dtype=bool)
    reach[:, start] = True
    for _ in range(S):
        new = reach | (np.einsum("bs,bst->bt", reach.astype(float), adj.astype(float)) > 0)
        if np.array_equal(new, reach):
            break
        reach = new
    return reach


def _completes_from(P: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Per point: whether the task is completed with probability 1 from every state it reaches,
    i.e. whether every reached state has a path of positive probability to completion (the
    states being finite; :func:`hrcopt.methods.bellman.completes` on the iteration trees, here
    on the chain of states of all points at once)."""
    B, S, _ = P.shape
    step = P[:, :, :S] > 0
    good = P[:, :, S] > 0
    for _ in range(S):
        new = good | np.any(step & good[:, None, :], axis=2)
        if np.array_equal(new, good):
            break
        good = new
    return np.all(good | ~reach, axis=1)


def evaluate_batch(table: TaskTable, p: np.ndarray, policies: np.ndarray, measures: Sequence[str] = (TIME,),
                   error_ratio: bool = False, tol: float = DEFAULT_TOL, start: int = 0) -> list[Evaluation]:
    """The exact :class:`Evaluation` of every point b: the humans' chance probabilities
    ``p[b]`` (from :meth:`TaskTable.chance_probabilities`) and the policy ``policies[b]``
    (slots at the decision nodes), the task played from its state ``start`` (an index of
    ``table.states``; default the first). InvalidGameError if a policy does not complete the
    task from a state it reaches (its expected time would be infinite). :func:`evaluate_tables`
    of one batch."""
    return evaluate_tables([(table, p, policies)], measures, error_ratio, tol, start)[0].points()


def evaluate_tables(jobs: Sequence[tuple[TaskTable, np.ndarray, np.ndarray]], measures: Sequence[str] = (TIME,),
                    error_ratio: bool | Sequence[bool] = False, tol: float = DEFAULT_TOL,
                    start: int = 0) -> list[Evaluations]:
    """The exact :class:`Evaluations` of several batches at once, ``jobs[j] = (table, p,
    policies)`` as in :func:`evaluate_batch`, each on its own table and played from its state
    ``start``; ``error_ratio`` for every batch or one flag per batch. The batches whose tasks
    share a specialisation (module docstring) go to it in one call when they start from the
    first state; the points it does not take, and every point when it does not apply, take the
    generic path, one batched solve per batch. InvalidGameError (naming the batch and the
    point) as :func:`evaluate_batch`."""
    checked = [(table, *_batch(table, p, policies)) for table, p, policies in jobs]
    flags = [bool(error_ratio)] * len(checked) if isinstance(error_ratio, (bool, np.bool_)) else [bool(r) for r in error_ratio]
    if len(flags) != len(checked):
        raise InvalidGameError(f"error_ratio gives {len(flags)} flags for {len(checked)} batches; expected one per batch")
    taken: list[tuple | None] = [None] * len(checked)
    if not set(measures) - {TIME} and start == 0:
        groups: dict[Callable, list[int]] = {}
        for j, (table, _, _) in enumerate(checked):
            special = getattr(type(table.task), "exact_statistics", None)
            if special is not None:
                groups.setdefault(special, []).append(j)
        for special, numbers in groups.items():
            for j, result in zip(numbers, special([checked[j] for j in numbers], [flags[j] for j in numbers], tol)):
                taken[j] = result
    return [_combine(table, p, policies, taken[j], measures, flags[j], tol, "" if len(checked) == 1 else f"batch {j}, ",
                     start) for j, (table, p, policies) in enumerate(checked)]


def _combine(table: TaskTable, p: np.ndarray, policies: np.ndarray, taken: tuple | None, measures: Sequence[str],
             error_ratio: bool, tol: float, label: str, start: int = 0) -> Evaluations:
    """One batch's :class:`Evaluations`: the specialisation's points (``taken``, or None) and
    the generic path's for the others."""
    B = p.shape[0]
    if taken is None:
        return _generic(table, p, policies, measures, error_ratio, tol, np.arange(B), label, start)
    points, mean, std, iterations, ratios = taken
    if points.size == B:  # every point (the indices are increasing)
        ratios = None if not error_ratio else np.asarray(ratios, dtype=float)
        return Evaluations(mean, std, {name: mean for name in measures}, iterations, ratios)
    rest = np.ones(B, dtype=bool)
    rest[points] = False
    rest = np.flatnonzero(rest)
    other = _generic(table, p[rest], policies[rest], measures, error_ratio, tol, rest, label)
    columns = []
    for special, generic in ((mean, other.mean), (std, other.std), (iterations, other.iterations)) + (
            ((ratios, other.error_ratio),) if error_ratio else ()):
        column = np.empty(B)
        column[points], column[rest] = special, generic
        columns.append(column)
    return Evaluations(columns[0], columns[1], {name: columns[0] for name in measures}, columns[2],
                       columns[3] if error_ratio else None)


def _generic(table: TaskTable, p: np.ndarray, policies: np.ndarray, measures: Sequence[str], error_ratio: bool,
             tol: float, numbers: np.ndarray, label: str = "", start: int = 0) -> Evaluations:
    """The generic path of :func:`evaluate_tables` (the module docstring's linear systems) from
    the state ``start``; ``numbers[b]``: point b's number in the caller's batch and ``label``
    the batch (for the error messages)."""
    B, S = p.shape[0], table.n_states
    if not 0 <= start < S:
        raise InvalidGameError(f"start must be the index of a state of the task's table (0..{S - 1}), got {start}")
    r = table.reach(table.edge_weights(p, policies))  # [b, node]
    leaves = table.leaves
    rl = r[:, leaves]
    P = _transitions(table, rl)
    reach = _reachable(P, start)
    proper = _completes_from(P, reach)
    if not proper.all():
        b = int(numbers[np.flatnonzero(~proper)[0]])
        raise InvalidGameError(f"{label}point {b}: the policy never completes the task from a state it reaches "
                               "(its expected time is infinite)")
    A = np.eye(S)[None] - P[:, :, :S]
    A = np.where(reach[:, :, None], A, np.eye(S)[None])

    def solve(rhs: np.ndarray) -> np.ndarray:
        try:
            return np.linalg.solve(A, np.where(reach, rhs, 0.0)[..., None])[..., 0]
        except np.linalg.LinAlgError:  # a probability of leaving a state below float precision (a theta of 1e-20)
            raise InvalidGameError("a point completes the task with a probability too small to compute in floating point "
                                   "from a state it reaches (its expected time is beyond 1e16 times an iteration)") from None

    time = table.measure(TIME)
    mean = solve(_per_state(table, rl * time[leaves]))
    m_ext = np.concatenate([mean, np.zeros((B, 1))], axis=1)
    m_next = m_ext[:, table.next_state[leaves]]
    second = solve(_per_state(table, rl * (time[leaves] ** 2 + 2.0 * time[leaves] * m_next)))
    var = second[:, start] - mean[:, start] ** 2
    var = np.where(np.abs(var) < 1e-12 * np.maximum(1.0, second[:, start]), 0.0, var)
    std = np.sqrt(np.maximum(var, 0.0))
    totals = {name: (mean[:, start] if name == TIME
                     else _expected_largest(table, rl, reach, table.iteration_values(name), start) if table.largest(name)
                     else solve(_per_state(table, rl * table.measure(name)[leaves]))[:, start])
              for name in measures}
    iterations = solve(_per_state(table, rl))[:, start]
    ratios = np.asarray(_error_ratio(table, P, rl, tol, start), dtype=float) if error_ratio else None
    return Evaluations(mean[:, start], std, totals, iterations, ratios)


def _expected_largest(table: TaskTable, rl: np.ndarray, reach: np.ndarray, values: np.ndarray, start: int) -> np.ndarray:
    """E[max over a game's iterations of ``values``] per point (the module docstring): ``rl``
    the leaves' reach probabilities per point, ``reach`` the states each point's chain reaches."""
    S = table.n_states
    leaf_values = values[table.leaves]
    levels = np.unique(leaf_values)
    eye = np.eye(S)[None]
    out = np.full(rl.shape[0], float(levels[0]))
    for low, v in zip(levels[:-1], levels[1:]):
        below = leaf_values < v
        A = np.where(reach[:, :, None], eye - _transitions(table, rl * below)[:, :, :S], eye)
        hit = np.where(reach, _per_state(table, rl * ~below), 0.0)
        out += (v - low) * np.linalg.solve(A, hit[..., None])[..., 0][:, start]
    return out


def evaluate(table: TaskTable, p: np.ndarray, policy: np.ndarray, measures: Sequence[str] = (TIME,),
             error_ratio: bool = False, tol: float = DEFAULT_TOL, start: int = 0) -> Evaluation:
    """:func:`evaluate_batch` of one point."""
    return evaluate_batch(table, p, policy, measures, error_ratio, tol, start)[0]


def _error_ratio(table: TaskTable, P: np.ndarray, rl: np.ndarray, tol: float, start: int = 0,
                 max_iterations: int = MAX_ITERATIONS) -> np.ndarray:
    leaves = table.leaves
    errors = table.measure(ERRORS)
    humans = table.measure(HUMAN_ACTIONS_MEASURE)[leaves]
    E = _transitions(table, rl, errors)
    if np.all(humans == 1):
        return _error_ratio_per_iteration(P, E, tol, max_iterations, start=start)
    return np.array([_error_ratio_by_count(table, rl[b], errors, humans, tol, max_iterations, start)
                     for b in range(P.shape[0])])


def _error_ratio_per_iteration(P: np.ndarray, E: np.ndarray, tol: float, max_iterations: int,
                               E2: np.ndarray | None = None, start: int = 0) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """One human action per iteration: N_ha is the number of iterations n; the games ending at
    iteration n add E[N_he; end at n] / n (and, with ``E2`` the transitions weighted by the
    squared error counts, E[N_he^2; end at n] / n^2 for the second moment)."""
    B, S, _ = P.shape
    mass = np.zeros((B, 1, S))
    mass[:, 0, start] = 1.0
    first = np.zeros((B, 1, S))
    second = np.zeros((B, 1, S))
    ratio = np.zeros(B)
    ratio2 = np.zeros(B)
    live = np.arange(B)
    for step in range(1, max_iterations + 1):
        new_mass = mass @ P
        new_first = first @ P + mass @ E
        ratio[live] += new_first[:, 0, S] / step
        if E2 is not None:
            new_second = second @ P + 2.0 * first @ E + mass @ E2
            ratio2[live] += new_second[:, 0, S] / step**2
            second = new_second[:, :, :S]
        mass, first = new_mass[:, :, :S], new_first[:, :, :S]
        if step % 4 == 0:
            running = mass.sum(axis=2)[:, 0] >= tol
            if not running.all():
                live, mass, first, second, P, E = live[running], mass[running], first[running], second[running], P[running], E[running]
                if E2 is not None:
                    E2 = E2[running]
                if live.size == 0:
                    return ratio if E2 is None else (ratio, ratio2)
    raise InvalidGameError(f"the error ratio did not converge to {tol:g} within {max_iterations} iterations")


def error_ratio_moments(table: TaskTable, p: np.ndarray, policy: np.ndarray, tol: float = DEFAULT_TOL) -> tuple[float, float]:
    """E[N_he / N_ha] and its population std per game, for a task with one human action per
    iteration (the sampling-error tolerance of Eq. 17's Monte Carlo estimate)."""
    p, policies = _batch(table, p, policy)
    r = table.reach(table.edge_weights(p, policies))  # [b, node]
    rl = r[:, table.leaves]
    if not np.all(table.measure(HUMAN_ACTIONS_MEASURE)[table.leaves] == 1):
        raise InvalidGameError("error_ratio_moments needs exactly one human action per iteration")
    errors = table.measure(ERRORS)
    P, E, E2 = _transitions(table, rl), _transitions(table, rl, errors), _transitions(table, rl, errors**2)
    m, q = _error_ratio_per_iteration(P, E, tol, MAX_ITERATIONS, E2)
    return float(m[0]), float(np.sqrt(max(q[0] - m[0] ** 2, 0.0)))


def _error_ratio_by_count(table: TaskTable, rl: np.ndarray, errors: np.ndarray, humans: np.ndarray, tol: float,
                          max_iterations: int, start: int = 0) -> float:
    """Any number of human actions per iteration: the chain over (state, N_ha so far)."""
    leaves = table.leaves
    S = table.n_states
    counts = sorted({int(h) for h in humans})
    W = {}
    for k in counts:
        sel = humans == k
        Wk = np.zeros((S, S + 1))
        Ek = np.zeros((S, S + 1))
        np.add.at(Wk, (table.node_state[leaves][sel], table.next_state[leaves][sel]), rl[sel])
        np.add.at(Ek, (table.node_state[leaves][sel], table.next_state[leaves][sel]), rl[sel] * errors[leaves][sel])
        W[k] = (Wk, Ek)
    mass = np.zeros((S, 1))
    mass[start, 0] = 1.0
    first = np.zeros((S, 1))
    ratio = 0.0
    for _ in range(max_iterations):
        width = mass.shape[1] + max(counts)
        new_mass = np.zeros((S + 1, width))
        new_first = np.zeros((S + 1, width))
        n = mass.shape[1]
        for k, (Wk, Ek) in W.items():
            new_mass[:, k:k + n] += Wk.T @ mass
            new_first[:, k:k + n] += Wk.T @ first + Ek.T @ mass
        ended = new_first[S, 1:]
        ratio += float(np.sum(ended / np.arange(1, width)))
        mass, first = new_mass[:S], new_first[:S]
        if mass.sum() < tol:
            return ratio
    raise InvalidGameError(f"the error ratio did not converge to {tol:g} within {max_iterations} iterations")

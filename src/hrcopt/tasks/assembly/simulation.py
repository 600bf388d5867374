"""The assembly task's specialisation of the generic simulation (Sec. 5.4): its robot policies
as reaction tables, and a compiled kernel that plays the paired games of the paper's robots.

A :class:`ReactionPolicy` maps the board at the *start of the iteration* (cubes correctly placed,
whether a wrong cube is on the board) and the human's action to the robot's reaction,
``table[placed, wrong, human_action_index] -> robot_action_index`` (actions indexed as
``HUMAN_ACTIONS = ("g", "w", "b")`` and ``ROBOT_ACTIONS = ("g", "w", "c")``). The paper's robots
(C1, C2, C3) react to the human's action only (Sec. 5.1.2: the iteration is the same every turn):
:meth:`ReactionPolicy.from_reactions`. :meth:`ReactionPolicy.slots` and
:meth:`ReactionPolicy.from_slots` convert to and from the generic form (a slot per decision node
of the task in array form, :mod:`hrcopt.methods.tabular`), on which the generic engine, the
exact evaluator and the Bellman method work.

The kernel (:func:`progressive_games`, numba) plays policies whose reactions answer b with c, w
with g and g with g or w on a board without a wrong cube (the paper's C1, C2 and C3 robots): a b
iteration then leaves the board unchanged and every other iteration places one or two cubes, so
a game is its sequence of at most ``cubes`` non-b human actions (g with probability
I1 / (I1 + I2)) with a Geometric(I1 + I2) number of b's before each. Per game and slot the
kernel draws one uniform and inverts the slot's distribution (b count and g/w); no per-iteration
loop. It is a specialisation of the generic paired engine (:mod:`hrcopt.sim.engine`), which the
tests show equal in distribution.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
import sys
from functools import cached_property

import numpy as np

from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.tasks.assembly.rules import HUMAN_ACTIONS, ROBOT_ACTIONS, Durations
from hrcopt.tasks.assembly.task import check_cubes

__all__ = ["COMPILED_ABOVE", "ReactionPolicy", "moments", "progressive_games", "progressive_numpy", "progressive_summary"]


@dataclass(frozen=True, eq=False)
class ReactionPolicy:
    """A robot policy ``table[placed, wrong, h] -> r`` (indices into HUMAN_ACTIONS and
    ROBOT_ACTIONS), of shape (cubes, 2, 3)."""

    table: np.ndarray
    name: str = "policy"
    #: The table's bytes (int8, six a cube): equal for equal tables (set at construction).
    key: bytes = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        table = np.asarray(self.table)
        if table.ndim != 3 or table.shape[1:] != (2, 3) or table.shape[0] < 1:
            raise InvalidGameError(
                f"a reaction policy table must have shape (cubes, 2, 3) = [placed, wrong, human action], got {table.shape}"
            )
        if not np.issubdtype(table.dtype, np.integer):
            if not np.all(np.equal(np.mod(table, 1), 0)):
                raise InvalidGameError("a reaction policy table holds robot action indices (integers 0, 1, 2)")
        table = table.astype(np.int8)
        if table.min() < 0 or table.max() >= len(ROBOT_ACTIONS):
            bad = table[(table < 0) | (table >= len(ROBOT_ACTIONS))].ravel()[0]
            raise InvalidGameError(
                f"robot action index {int(bad)} in the policy table; expected 0, 1 or 2 ({', '.join(ROBOT_ACTIONS)})"
            )
        table.setflags(write=False)
        object.__setattr__(self, "table", table)
        object.__setattr__(self, "key", table.tobytes())

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_reactions(cls, reactions: Mapping[str, str], cubes: int, name: str | None = None) -> ReactionPolicy:
        """A stationary policy: the robot answers each human action a with ``reactions[a]``
        whatever the board (the paper's C1, C2 and C3 robots)."""
        cubes = check_cubes(cubes)
        missing = [h for h in HUMAN_ACTIONS if h not in reactions]
        if missing:
            raise UnknownActionError(f"the reaction table has no reaction to human action(s) {', '.join(missing)}")
        extra = [h for h in reactions if h not in HUMAN_ACTIONS]
        if extra:
            raise UnknownActionError(f"unknown human action {extra[0]!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
        row = []
        for h in HUMAN_ACTIONS:
            r = reactions[h]
            if r not in ROBOT_ACTIONS:
                raise UnknownActionError(f"unknown robot action {r!r} (reaction to {h!r}); expected one of {', '.join(ROBOT_ACTIONS)}")
            row.append(ROBOT_ACTIONS.index(r))
        table = np.broadcast_to(np.array(row, dtype=np.int8), (cubes, 2, 3)).copy()
        label = name if name is not None else "".join(f"{h}{reactions[h]}" for h in HUMAN_ACTIONS)
        return cls(table, label)

    # -- queries --------------------------------------------------------------------------
    @property
    def cubes(self) -> int:
        return int(self.table.shape[0])

    def reaction(self, placed: int, wrong: bool | int, human_action: str) -> str:
        """The robot's action in state (placed, wrong) after the human's action."""
        if human_action not in HUMAN_ACTIONS:
            raise UnknownActionError(f"unknown human action {human_action!r}; expected one of {', '.join(HUMAN_ACTIONS)}")
        if not 0 <= placed < self.cubes:
            raise InvalidGameError(f"placed must be in 0..{self.cubes - 1} for a {self.cubes}-cube policy, got {placed!r}")
        return ROBOT_ACTIONS[int(self.table[placed, int(bool(wrong)), HUMAN_ACTIONS.index(human_action)])]

    @cached_property
    def reactions(self) -> dict[str, str] | None:
        """The reaction table if the policy is stationary (same reactions in every state), else None."""
        first = self.table[0, 0]
        if np.all(self.table == first):
            return {h: ROBOT_ACTIONS[int(r)] for h, r in zip(HUMAN_ACTIONS, first)}
        return None

    @cached_property
    def progressive_reactions(self) -> tuple[int, int, int] | None:
        """The reactions (r_g, r_w, r_b) when the policy allows the engine's fast path, else None.

        Starting from an empty board, if the robot answers b with c in every state without a
        wrong cube, the wrong cube is always removed at once: the states with ``wrong = 1`` are
        never seen and a b iteration leaves the board as it was. If moreover the rows of the
        states without a wrong cube are equal, g is answered by g or w and w by g, every non-b
        iteration places at least one cube: a game is then fully described by its sequence of
        non-b human actions (at most ``cubes`` of them) and the number of b's before each.
        """
        rows = self.table[:, 0, :]
        if not np.all(rows == rows[0]):
            return None
        r_g, r_w, r_b = (int(x) for x in rows[0])
        g, w, c = (ROBOT_ACTIONS.index(x) for x in ("g", "w", "c"))
        if r_b == c and r_w == g and r_g in (g, w):
            return r_g, r_w, r_b
        return None

    def with_cubes(self, cubes: int) -> ReactionPolicy:
        """The same stationary policy for another puzzle size."""
        reactions = self.reactions
        if reactions is None:
            if check_cubes(cubes) == self.cubes:
                return self
            raise InvalidGameError(
                f"policy {self.name!r} is state-dependent for {self.cubes} cubes; it cannot be used for {cubes} cubes"
            )
        return ReactionPolicy.from_reactions(reactions, cubes, self.name)

    # -- the generic form ------------------------------------------------------------------
    def slots(self, table) -> np.ndarray:  # noqa: ANN001 - a TaskTable of an AssemblyTask
        """The policy on the task in array form: at every decision node (a board at the start
        of the iteration and the human's action), the slot of the reaction among the legal
        actions there. InvalidGameError if the reaction is not legal (a g after a b when
        corrections are immediate)."""
        policy = np.full(table.n_nodes, -1, dtype=np.int64)
        for n in table.decisions:
            board = table.state_of(n)
            human = table.turns[n].actions[0]
            if board.placed >= self.cubes:
                raise InvalidGameError(f"policy {self.name!r} is for {self.cubes} cubes; the task has {board.cubes}")
            reaction = ROBOT_ACTIONS[int(self.table[board.placed, int(board.wrong), HUMAN_ACTIONS.index(human)])]
            try:
                policy[n] = table.legal[n].index(reaction)
            except ValueError:
                raise InvalidGameError(
                    f"policy {self.name!r} answers {human!r} on {board!r} with {reaction!r}, which is not legal there "
                    f"({', '.join(table.legal[n])})"
                ) from None
        return policy

    @classmethod
    def from_slots(cls, table, policy: np.ndarray, name: str = "policy") -> ReactionPolicy:  # noqa: ANN001
        """The reaction table of a generic policy on an assembly task's table; a decision
        point the table does not have (a board no play reaches) gets g after g and w, c after
        b, and c on a board with a wrong cube."""
        cubes = table.task.cubes
        out = np.broadcast_to(np.array([0, 0, 2], dtype=np.int8), (cubes, 2, 3)).copy()
        out[:, 1, :] = 2
        for n in table.decisions:
            board = table.state_of(n)
            human = table.turns[n].actions[0]
            out[board.placed, int(board.wrong), HUMAN_ACTIONS.index(human)] = ROBOT_ACTIONS.index(table.legal[n][int(policy[n])])
        return cls(out, name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ReactionPolicy) and np.array_equal(self.table, other.table)

    def __hash__(self) -> int:  # a bytes object keeps its hash once computed
        return hash(self.key)  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        reactions = self.reactions
        body = reactions if reactions is not None else f"state-dependent, {self.cubes} cubes"
        return f"ReactionPolicy({self.name!r}, {body})"



#: Above this many games in one call, the compiled kernel (numba) plays them; below, numpy does,
#: vectorised over the games: loading numba and its cached kernel costs more than those games.
COMPILED_ABOVE = 1_000_000


def _kernel_inputs(cubes: int, durations: Durations, probabilities: np.ndarray, games: int, rng: np.random.Generator,
                   compiled: bool | None) -> tuple:
    """The uniforms (one per game and slot) and the kernels' arguments; whether to compile."""
    cubes = check_cubes(cubes)
    u = rng.random((games, cubes))
    p = np.asarray(probabilities, dtype=float)
    p = p / p.sum()
    i3 = float(p[2]) if p[2] > 1e-12 else 0.0
    th = np.asarray(durations.human, dtype=np.float64)
    tr = np.asarray(durations.robot, dtype=np.float64)
    if compiled is None:
        compiled = games > COMPILED_ABOVE or "hrcopt.tasks.assembly._kernel" in sys.modules
    return (u, float(p[0]), i3, th, tr), compiled


def progressive_games(cubes: int, durations: Durations, probabilities: np.ndarray, games: int, rng: np.random.Generator,
                      r_g_a: int, r_g_b: int, compiled: bool | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paired games of two progressive policies (their answers to g: 0 = g, 1 = w), from one
    uniform per (game, slot): per-game times of the first and of the second, and the first's
    N_he / N_ha. ``probabilities`` are (I1, I2, I3). ``compiled``: play them with the numba
    kernel (True), with numpy (False) or by size (None: numba above :data:`COMPILED_ABOVE`
    games, or when it is loaded already); both do the same arithmetic."""
    args, compiled = _kernel_inputs(cubes, durations, probabilities, games, rng, compiled)
    if compiled:
        from hrcopt.tasks.assembly._kernel import progressive_kernel

        return progressive_kernel(*args, r_g_a, r_g_b)
    return progressive_numpy(*args, r_g_a, r_g_b)


def progressive_summary(cubes: int, durations: Durations, probabilities: np.ndarray, games: int, rng: np.random.Generator,
                        r_g_a: int, r_g_b: int, compiled: bool | None = None) -> tuple[tuple, tuple, float]:
    """:func:`progressive_games` reduced to what a point of the sweep reports: (mean, std, min,
    max) of the first policy's times, the same of the second's, and the first's mean N_he/N_ha.
    Compiled, the games are reduced inside the kernel, without the GIL (a sweep's threads then
    run in parallel); with numpy, summed in the same order (the same numbers to the last bit)."""
    args, compiled = _kernel_inputs(cubes, durations, probabilities, games, rng, compiled)
    if compiled:
        from hrcopt.tasks.assembly._kernel import progressive_summary as summary

        return summary(*args, r_g_a, r_g_b)
    ta, tb, ratio = progressive_numpy(*args, r_g_a, r_g_b)
    first = moments(ta)
    return first, (first if r_g_a == r_g_b else moments(tb)), moments(ratio)[0]  # the same policy: the same games


def moments(x: np.ndarray) -> tuple[float, float, float, float]:
    """The compiled kernel's (mean, population std, min, max): sequential sums (``cumsum``, not
    numpy's pairwise ``sum``), two passes, in the kernel's order."""
    mean = float(np.cumsum(x)[-1]) / x.size
    d = x - mean
    return mean, math.sqrt(float(np.cumsum(d * d)[-1]) / x.size), float(x.min()), float(x.max())


def progressive_numpy(u: np.ndarray, i1: float, i3: float, th: np.ndarray, tr: np.ndarray, r_g_a: int,
                      r_g_b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compiled kernel's games (:func:`hrcopt.tasks.assembly._kernel.progressive_kernel`,
    whose docstring says how a uniform gives a slot's b count and g or w), vectorised over the
    games with numpy, slot by slot: the same operations in the same order, so the same numbers
    (numpy's log and exp, used when I3 > 0.6, may round differently from the compiled ones in
    the last bit, which can move a draw at the edge of an interval)."""
    games, width = u.shape
    p = 1.0 - i3
    log_i3 = np.log(i3) if i3 > 0.0 else -np.inf
    q_g = i1 / p
    by_log = i3 > 0.6
    t_b = th[2] + tr[2]
    t_w = th[1] + tr[0]
    same = r_g_a == r_g_b
    placed_a = np.zeros(games, dtype=np.int32)
    placed_b = np.full(games, width if same else 0, dtype=np.int32)
    ta = np.zeros(games)
    tb = np.zeros(games)
    errors = np.zeros(games, dtype=np.int32)
    actions = np.zeros(games, dtype=np.int32)
    for j in range(width):
        live_a = placed_a < width
        live_b = placed_b < width
        if not (live_a.any() or live_b.any()):
            break
        v = 1.0 - u[:, j]
        nb = np.zeros(games, dtype=np.int32)
        good = v - i3 <= i1
        run = v <= i3
        if run.any():
            vr = v[run]
            if by_log:
                k = np.floor(np.log(vr) / log_i3).astype(np.int32)
                hi = np.exp(k * log_i3)
                over = vr > hi  # rounding at an interval's edge
                k = np.where(over, k - 1, k)
                hi = np.where(over, np.exp(k * log_i3), hi)
                lo = hi * i3
                under = vr <= lo
                k = np.where(under, k + 1, k)
                hi, lo = np.where(under, lo, hi), np.where(under, lo * i3, lo)
            else:  # few b's expected: walk down the intervals (only the draws still walking)
                k = np.ones(vr.size, dtype=np.int32)
                hi = np.full(vr.size, i3)
                lo = np.full(vr.size, i3 * i3)
                walking = np.flatnonzero(vr <= lo)
                while walking.size:
                    k[walking] += 1
                    hi[walking] = lo[walking]
                    lo[walking] *= i3
                    walking = walking[vr[walking] <= lo[walking]]
            nb[run] = k
            good[run] = (vr - lo) <= q_g * (hi - lo)
        ta, placed_a, errors, actions = _slot(ta, placed_a, live_a, nb, good, width, t_b, t_w, th[0], tr[r_g_a], r_g_a,
                                             errors, actions)
        if not same:
            tb, placed_b, _, _ = _slot(tb, placed_b, live_b, nb, good, width, t_b, t_w, th[0], tr[r_g_b], r_g_b)
    return ta, (ta.copy() if same else tb), errors / actions


def _slot(t, placed, live, nb, good, width, t_b, t_w, t_h, t_r, r_g, errors=None, actions=None):  # noqa: ANN001, ANN202
    """One slot of every live game: nb b's (each answered by c), then g (answered by r_g) or w
    (answered by g), as the compiled kernel plays it (one addition per game for each)."""
    t = t + (nb * t_b) * live
    if errors is not None:
        errors = errors + nb * live
        actions = actions + (nb + 1) * live
    g = live & good
    placed = placed + g
    last = g & (placed >= width)
    t = t + np.where(g, np.where(last, t_h, t_h + t_r), np.where(live, t_w, 0.0))
    placed = placed + (g & ~last & (r_g == 0)) + (live & ~good)
    return t, placed, errors, actions

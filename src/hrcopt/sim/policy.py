"""Robot policies for the assembly task (Sec. 5.4) as the simulator and the exact evaluator see them.

A policy maps the board state seen by the robot at the *start of the iteration* (cubes
correctly placed, whether a wrong cube is on the board) and the human's action of that
iteration to the robot's reaction:

    ``table[placed, wrong, human_action_index] -> robot_action_index``

with ``placed`` in 0..cubes-1, ``wrong`` in {0, 1}, human actions indexed as
``HUMAN_ACTIONS = ("g", "w", "b")`` and robot actions as ``ROBOT_ACTIONS = ("g", "w", "c")``.
The paper's robots (C1, C2, C3) react to the human's action only (Sec. 5.1.2: the iteration
is the same every turn): :meth:`ReactionPolicy.from_reactions` turns such a reaction table,
produced by the framework's d_{M,S} (:func:`hrcopt.tasks.assembly.robot`), into a
stationary policy. State-dependent policies (e.g. optimal ones) give the whole table.

The board dynamics come from :class:`hrcopt.tasks.assembly.Board`; :func:`board_transitions`
tabulates them once per puzzle size for the vectorized engine and the exact evaluator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.humans import HUMAN_ACTIONS, HumanModel
from hrcopt.tasks.assembly import ROBOT_ACTIONS, Board, Durations, robot

__all__ = [
    "ReactionPolicy",
    "BoardTransitions",
    "board_transitions",
    "case_policy",
    "case_reactions",
    "check_cubes",
    "state_index",
]


def check_cubes(cubes: object) -> int:
    """The puzzle size: an integer >= 1."""
    if type(cubes) is int and cubes >= 1:
        return cubes
    if isinstance(cubes, bool) or not isinstance(cubes, (int, np.integer)) or int(cubes) < 1:
        raise InvalidGameError(f"cubes must be an integer >= 1, got {cubes!r}")
    return int(cubes)


def state_index(placed: int, wrong: int) -> int:
    """Index of the board state (placed, wrong) in the flattened tables: ``2 * placed + wrong``."""
    return 2 * int(placed) + int(wrong)


@dataclass(frozen=True, eq=False)
class ReactionPolicy:
    """A robot policy ``table[placed, wrong, h] -> r`` (indices into HUMAN_ACTIONS and
    ROBOT_ACTIONS), of shape (cubes, 2, 3)."""

    table: np.ndarray
    name: str = "policy"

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

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ReactionPolicy) and np.array_equal(self.table, other.table)

    def __hash__(self) -> int:
        return hash((self.table.shape, self.table.tobytes()))

    def __repr__(self) -> str:
        reactions = self.reactions
        body = reactions if reactions is not None else f"state-dependent, {self.cubes} cubes"
        return f"ReactionPolicy({self.name!r}, {body})"


@lru_cache(maxsize=4096)
def _case_reactions(case: str, durations: Durations, model: HumanModel | None) -> tuple[tuple[str, str], ...]:
    return tuple(robot(case, durations, model).reactions.items())


def case_reactions(case: str, durations: Durations, model: HumanModel | None = None) -> dict[str, str]:
    """The reaction table of the framework's robot for case C1, C2 or C3 (C3 needs the model);
    cached per (case, durations, model), since building the robot solves the iteration's tree."""
    if case.upper() != "C3":
        model = None
    return dict(_case_reactions(case.upper(), durations, model))


def case_policy(case: str, cubes: int, durations: Durations, model: HumanModel | None = None) -> ReactionPolicy:
    """The stationary policy of the framework's robot for case C1, C2 or C3 (cached)."""
    if case not in ("C1", "C2", "C3"):
        case = case.upper()
    return _case_policy(case, cubes, durations, model if case == "C3" else None)


@lru_cache(maxsize=65536)
def _case_policy(case: str, cubes: int, durations: Durations, model: HumanModel | None) -> ReactionPolicy:
    return ReactionPolicy.from_reactions(case_reactions(case, durations, model), check_cubes(cubes), case)


@dataclass(frozen=True)
class BoardTransitions:
    """The board dynamics of :class:`Board` for one puzzle size, tabulated.

    States are indexed by :func:`state_index`; index ``2 * cubes`` is the completed puzzle.
    ``after_human[s, h]``: the state after the human's action h (the completed index if that
    action completes the puzzle: the robot does not act). ``after_robot[s, r]``: the state
    after the robot's action r in state s (s being the state after the human's action).
    """

    cubes: int
    after_human: np.ndarray
    after_robot: np.ndarray

    @property
    def states(self) -> int:
        return 2 * self.cubes

    @property
    def done(self) -> int:
        return 2 * self.cubes


@lru_cache(maxsize=64)
def board_transitions(cubes: int) -> BoardTransitions:
    """Tabulate :meth:`Board.after_human` and :meth:`Board.after_robot` for ``cubes`` cubes."""
    cubes = check_cubes(cubes)
    done = 2 * cubes

    def index(board: Board) -> int:
        return done if board.complete else state_index(board.placed, board.wrong)

    after_human = np.empty((done, 3), dtype=np.int64)
    after_robot = np.empty((done, 3), dtype=np.int64)
    for placed in range(cubes):
        for wrong in (0, 1):
            board = Board(cubes, placed, bool(wrong))
            s = state_index(placed, wrong)
            for k, h in enumerate(HUMAN_ACTIONS):
                after_human[s, k] = index(board.after_human(h))
            for k, r in enumerate(ROBOT_ACTIONS):
                after_robot[s, k] = index(board.after_robot(r))
    after_human.setflags(write=False)
    after_robot.setflags(write=False)
    return BoardTransitions(cubes, after_human, after_robot)

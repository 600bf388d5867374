"""The robot's turn (Supplementary Sec. 2, Fig. S1), recorded in the study database.

"First, the participant finishes their turn. Then, it is the turn of the robot": perception
(the camera's image gives the puzzle's state and the human's action, :mod:`hrcopt.robot.perception`),
the decision (d_{M,S} on the case's utilities, Eq. 6 and 12: the study's own turn,
:meth:`hrcopt.study.Study.play_turn`, which records it), and the robot's action: it says that it
passes (A_{r,w}) or speaks and points at the cube to move (A_{r,c}, A_{r,g}; Nao did not move
the cubes itself, Sec. 5.3.1: the human carries out the instruction, and the robot looks
until the board shows it done).

:class:`RobotLoop` holds the steps, for an event-driven caller (the ROS node);
:func:`run_session` drives them with a camera and a way to learn when the human's turn ends
(``hrcopt robot run``). Every turn lands in the same tables, in the same schema, as the web
sessions, so ``hrcopt study export`` and ``hrcopt study report`` (Table 3, Figure 5) work on it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, TextIO

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.camera import Camera
from hrcopt.robot.perception import Perceiver, PuzzleState, identify_action
from hrcopt.study.puzzles import Puzzle, PuzzleBoard
from hrcopt.study.session import Study
from hrcopt.tasks.assembly.moves import HumanAction

#: how often the robot says its instruction again before it gives up on a session
MAX_REMINDERS = 3
#: captures of one moment before the robot says it cannot see the board
MAX_RETAKES = 5


class RobotLoopError(HrcoptError):
    """The loop cannot go on (the board does not match, images ran out...); the session stays
    open and resumes later."""


@dataclass(frozen=True)
class PointTarget:
    """Where the robot points: ``what`` (a cube or a slot) at (x, y, z) mm in the board frame."""

    what: str
    x_mm: float
    y_mm: float
    z_mm: float


@dataclass(frozen=True)
class Decision:
    """One iteration as the robot plays it: the human's perceived action, the robot's action
    (Eq. 11), the cube and slot it names, what it says, where it points, and the accounted
    times of Table 3."""

    session_id: str
    turn: int
    human_action: str
    human_cube: str | None
    human_slot: str | None
    timed_out: bool
    robot_action: str | None
    robot_cube: str | None
    robot_slot: str | None
    says: str
    point_at: tuple[PointTarget, ...] = ()
    iteration_time_s: float = 0.0
    task_time_s: float = 0.0
    complete: bool = False
    utilities: dict | None = None

    def as_dict(self) -> dict:
        return {"session": self.session_id, "turn": self.turn, "human_action": self.human_action, "human_cube": self.human_cube,
                "human_slot": self.human_slot, "timed_out": self.timed_out, "robot_action": self.robot_action,
                "robot_cube": self.robot_cube, "robot_slot": self.robot_slot, "says": self.says,
                "point_at": [{"what": p.what, "x_mm": round(p.x_mm, 1), "y_mm": round(p.y_mm, 1), "z_mm": round(p.z_mm, 1)}
                             for p in self.point_at],
                "iteration_time_s": self.iteration_time_s, "task_time_s": self.task_time_s, "complete": self.complete,
                "utilities": self.utilities}


class Robot(Protocol):
    """What the loop asks of a robot: to speak, and to carry out a decision (speak and point)."""

    def say(self, text: str) -> None: ...

    def act(self, decision: Decision) -> None: ...

    def close(self) -> None: ...


class ConsoleRobot:
    """A robot that prints what it would do (``--robot console``)."""

    def __init__(self, out: TextIO | None = None) -> None:
        import sys

        self.out = out if out is not None else sys.stdout

    def say(self, text: str) -> None:
        print(f"robot says: {text}", file=self.out, flush=True)

    def act(self, decision: Decision) -> None:
        for p in decision.point_at:
            print(f"robot points at {p.what} ({p.x_mm:.0f}, {p.y_mm:.0f}, {p.z_mm:.0f}) mm", file=self.out, flush=True)
        self.say(decision.says)

    def close(self) -> None:
        pass


@dataclass(frozen=True)
class TurnOutcome:
    """What one end of a human turn gave: ``kind`` is ``played`` (``decision`` recorded),
    ``unsure`` (capture again), or ``illegal`` (``human.reason``; nothing recorded)."""

    kind: str
    state: PuzzleState
    human: HumanAction | None = None
    decision: Decision | None = None


@dataclass
class RobotLoop:
    """The steps of the robot's turn over one study session (Fig. S1)."""

    study: Study
    session_id: str
    perceiver: Perceiver
    robot: Robot
    decisions: list[Decision] = field(default_factory=list)

    def __post_init__(self) -> None:
        row = self.study.session_row(self.session_id)
        self.puzzle: Puzzle = self.study.puzzle_of(row)
        if self.perceiver.layout.puzzle.id != self.puzzle.id:
            raise RobotLoopError(f"the perceiver's board is {self.perceiver.layout.puzzle.id!r}, the session's puzzle {self.puzzle.id!r}")
        self.layout: BoardLayout = self.perceiver.layout

    # -- what the session says ----------------------------------------------------------------
    @property
    def expected(self) -> PuzzleBoard:
        """The board as the study has it: after the last human move and the robot's instruction."""
        state = self.study.state(self.session_id)
        return PuzzleBoard.from_positions(self.puzzle, [(p["slot"], p["cube"]) for p in state["board"]["positions"]])

    @property
    def finished(self) -> bool:
        return self.study.session_row(self.session_id)["status"] == "finished"

    def start(self) -> None:
        """Start (or resume) the session in the study."""
        self.study.start(self.session_id)

    def begin_human_turn(self) -> None:
        """The robot's turn is over: the human's clock starts now."""
        self.study.begin_turn(self.session_id)

    def shows_expected(self, image: np.ndarray) -> tuple[bool, PuzzleState]:
        """Whether the image shows the board as the study has it (the robot's instruction
        carried out, or the board as it was before an illegal move)."""
        state = self.perceiver.perceive(image)
        return state.exact and state.by_slot == self.expected.by_slot, state

    # -- the robot's turn ------------------------------------------------------------------------
    def end_of_human_turn(self, image: np.ndarray, timed_out: bool = False) -> TurnOutcome:
        """Perceive the board, identify the human's action (Eq. 10), and, when it is a move of
        the game, record the turn with the robot's decision and carry it out."""
        state = self.perceiver.perceive(image)
        if not state.exact:
            return TurnOutcome("unsure", state)
        human = identify_action(self.expected, state, self.puzzle)
        if not human.legal:
            return TurnOutcome(human.action, state, human)
        result = self.study.play_turn(self.session_id, human.cube, human.slot, timeout=timed_out and human.action == "w")
        decision = self._decision(result.turn, result.state, state)
        self.decisions.append(decision)
        self.robot.act(decision)
        return TurnOutcome("played", state, human, decision)

    def _decision(self, turn: dict, session: dict, seen: PuzzleState) -> Decision:
        complete = session["status"] == "finished"
        says = turn["robot_says"] if turn["robot_action"] is not None else "The puzzle is complete."
        points: list[PointTarget] = []
        if turn["robot_cube"] is not None:
            cube, slot = turn["robot_cube"], turn["robot_slot"]
            sighting = next((s for s in seen.sightings if s.cube == cube), None)
            if turn["robot_action"] == "g" and sighting is not None:
                points.append(PointTarget(f"cube {cube}", sighting.x_mm, sighting.y_mm, self.layout.cube_mm))
            x, y = self.layout.slots[slot]
            points.append(PointTarget(f"slot {slot}", x, y, self.layout.cube_mm if turn["robot_action"] == "c" else 0.0))
        return Decision(self.session_id, turn["k"], turn["human_action"], turn["cube"], turn["slot"], turn["timed_out"],
                        turn["robot_action"], turn["robot_cube"], turn["robot_slot"], says, tuple(points),
                        turn["iteration_time_s"], session["task_time_s"], complete, turn["utilities"])

    def illegal_notice(self, human: HumanAction) -> str:
        board = self.expected
        placed = ", ".join(f"{c} in {s}" for s, c in board.positions) or "no cube on the board"
        return f"That is not a legal move: {human.reason}. Please put the board back as it was: {placed}."


def run_session(loop: RobotLoop, camera: Camera, wait_for_turn_end: Callable[[float], bool], *, turn_limit_s: float,
                pause: Callable[[float], None] = time.sleep, recapture_s: float = 0.5, instruction_wait_s: float = 5.0,
                on_decision: Callable[[Decision], None] | None = None) -> list[Decision]:
    """Play the session to its end: check that the board shows the session's state; then each
    iteration, wait for the human's turn to end (``wait_for_turn_end(limit)`` returns False
    when the limit ran out: the 20 s turn of Sec. 5.3.1), perceive, decide, act, and after an
    instruction look until the board shows it carried out (reminding up to ``MAX_REMINDERS``
    times). Returns the decisions; a session that cannot go on raises :class:`RobotLoopError`
    and stays open."""
    loop.start()
    _wait_until_expected(loop, camera, pause, recapture_s, "Please set up the board: {board}.", instruction_wait_s)
    while not loop.finished:
        loop.begin_human_turn()
        timed_out = not wait_for_turn_end(turn_limit_s)
        outcome = None
        for _ in range(MAX_RETAKES):
            outcome = loop.end_of_human_turn(camera.capture(), timed_out)
            if outcome.kind != "unsure":
                break
            pause(recapture_s)
        assert outcome is not None
        if outcome.kind == "unsure":
            loop.robot.say("I cannot see the board well. Please keep the cubes in view and your hands off the board.")
            raise RobotLoopError(f"session {loop.session_id}: after {MAX_RETAKES} images the board is still unclear "
                                 f"({outcome.state.describe()}); the session stays open")
        if outcome.kind == "illegal":
            loop.robot.say(loop.illegal_notice(outcome.human))  # type: ignore[arg-type]
            _wait_until_expected(loop, camera, pause, recapture_s, "Please put the board back as it was: {board}.", instruction_wait_s)
            continue
        decision = outcome.decision
        assert decision is not None
        if on_decision is not None:
            on_decision(decision)
        if decision.robot_action in ("g", "c") and decision.robot_cube is not None:
            pause(instruction_wait_s)
            _wait_until_expected(loop, camera, pause, recapture_s, decision.says, instruction_wait_s)
            if decision.complete:
                loop.robot.say("The puzzle is complete.")
    return loop.decisions


def _wait_until_expected(loop: RobotLoop, camera: Camera, pause, recapture_s: float, sentence: str, instruction_wait_s: float) -> None:
    """Capture until the board shows the study's state; say ``sentence`` again each time it
    does not (``{board}`` is the expected board), at most ``MAX_REMINDERS`` times."""
    for reminder in range(MAX_REMINDERS + 1):
        for _ in range(MAX_RETAKES):
            ok, state = loop.shows_expected(camera.capture())
            if ok:
                return
            if state.exact:
                break
            pause(recapture_s)
        if reminder == MAX_REMINDERS:
            break
        placed = ", ".join(f"{c} in {s}" for s, c in loop.expected.positions) or "no cube on the board"
        loop.robot.say(sentence.format(board=placed))
        pause(instruction_wait_s)
    raise RobotLoopError(f"session {loop.session_id}: the board shows {state.describe()}, expected "
                         f"{', '.join(f'{c} in {s}' for s, c in loop.expected.positions) or 'no cube on the board'}; "
                         "the session stays open")


# -- a scripted human, for tests, demos and the benchmark ------------------------------------------------
def scripted_move(board: PuzzleBoard, action: str) -> tuple[str | None, str | None]:
    """A human move of kind ``action`` (Eq. 10) on ``board``: ``g`` the first free cube whose
    solution slot is empty, into it; ``b`` the first free cube into the first empty slot that
    is not its own; ``w`` a pass."""
    if action == "w":
        return None, None
    for cube in board.free_cubes:
        for slot in board.empty_slots:
            if (board.is_right(slot, cube)) == (action == "g"):
                return cube, slot
    raise RobotLoopError(f"no {'good' if action == 'g' else 'bad'} move is possible on {board.positions or 'the empty board'}; "
                         "expected one of g, w, b that the board allows")


def scripted_session(study: Study, session_id: str, human_actions: Sequence[str]) -> list[PuzzleBoard]:
    """Play ``human_actions`` in the study session (the robot's instructions carried out) and
    return every board the robot's camera sees: the first board, then after each human move
    the board, and after each instruction of the robot the board with it carried out."""
    study.start(session_id)
    row = study.session_row(session_id)
    puzzle = study.puzzle_of(row)
    board = PuzzleBoard.from_positions(puzzle, [(p["slot"], p["cube"]) for p in study.state(session_id)["board"]["positions"]])
    boards = [board]
    for k, action in enumerate(human_actions):
        if action not in ("g", "w", "b"):
            raise RobotLoopError(f"human action {k + 1} must be one of g, w, b, got {action!r}")
        if study.session_row(session_id)["status"] == "finished":
            raise RobotLoopError(f"the puzzle is complete after {k} human actions; {len(human_actions)} were given")
        cube, slot = scripted_move(board, action)
        result = study.play_turn(session_id, cube, slot)
        boards.append(board if cube is None else board.place(cube, slot))  # type: ignore[arg-type]
        board = PuzzleBoard.from_positions(puzzle, [(p["slot"], p["cube"]) for p in result.state["board"]["positions"]])
        if result.turn["robot_cube"] is not None and result.turn["robot_action"] in ("g", "c") and board != boards[-1]:
            boards.append(board)
    return boards

"""The robot's turn (Supplementary Sec. 2, Fig. S1) for a study session of any task, recorded in
the study database.

"First, the participant finishes their turn. Then, it is the turn of the robot": the loop learns
what the human did from a *source* (:mod:`hrcopt.robot.sources`: the puzzle's board through a
camera and the ArUco perceiver, or JSON lines giving the human's action or the task's state for
a task without a camera); the study records the turn with the robot's decision (d_{M,S} on the
session's metric set, Eq. 6 and 12: :meth:`hrcopt.study.Study.play_turn`, the one decision path
of the web study too); and the robot carries it out through a backend (:class:`Robot`: the
console, a Nao, the ROS node's topics): it says what it does, and on the puzzle it points at
the cube to move (A_{r,c}, A_{r,g}; Nao did not move the cubes itself, Sec. 5.3.1: the human
carries out the instruction, and the camera looks until the board shows it done).

:class:`RobotLoop` holds the steps, and :meth:`RobotLoop.run` plays the session to its end
(``hrcopt robot run``, the ROS node). Every turn lands in the same tables, in the same schema,
as the web sessions, so ``hrcopt study export`` (and, for the puzzle, ``hrcopt study report``:
Table 3, Figure 5) work on it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, TextIO

from hrcopt.errors import HrcoptError
from hrcopt.study.plays import PuzzlePlay
from hrcopt.study.puzzles import PuzzleBoard
from hrcopt.study.session import Study


class RobotLoopError(HrcoptError):
    """The loop cannot go on (the board does not match, the images or the lines ran out...); the
    session stays open and resumes later."""


@dataclass(frozen=True)
class PointTarget:
    """Where the robot points: ``what`` (a cube or a slot) at (x, y, z) mm in the board frame."""

    what: str
    x_mm: float
    y_mm: float
    z_mm: float


@dataclass(frozen=True)
class Move:
    """What the human did in a turn, as the study records it: the puzzle's ``cube`` and ``slot``
    (neither: a pass), or a task's ``action``; ``timed_out``: the turn was left to the clock
    (the study records the pass, or the task's timeout action); ``duration_s``: how long the
    human's turn took, when the source measured it (None: the study's clock measures it)."""

    cube: str | None = None
    slot: str | None = None
    action: str | None = None
    timed_out: bool = False
    duration_s: float | None = None


@dataclass(frozen=True)
class Decision:
    """One iteration as the robot plays it: the human's action (Eq. 10 on the puzzle, with its
    cube and slot), the robot's action (Eq. 11; None: the human completed the task), the cube
    and slot it names on the puzzle, what it says, where it points, the accounted times of
    Table 3, the utilities of its actions (Eq. 12) and, for a task, its ``state`` after the
    turn (units done and flags, as the task writes it)."""

    session_id: str
    turn: int
    human_action: str
    timed_out: bool
    robot_action: str | None
    says: str
    human_cube: str | None = None
    human_slot: str | None = None
    robot_cube: str | None = None
    robot_slot: str | None = None
    point_at: tuple[PointTarget, ...] = ()
    iteration_time_s: float = 0.0
    task_time_s: float = 0.0
    complete: bool = False
    utilities: dict | None = None
    state: dict | None = None

    def as_dict(self) -> dict:
        return {"session": self.session_id, "turn": self.turn, "human_action": self.human_action, "human_cube": self.human_cube,
                "human_slot": self.human_slot, "timed_out": self.timed_out, "robot_action": self.robot_action,
                "robot_cube": self.robot_cube, "robot_slot": self.robot_slot, "says": self.says,
                "point_at": [{"what": p.what, "x_mm": round(p.x_mm, 1), "y_mm": round(p.y_mm, 1), "z_mm": round(p.z_mm, 1)}
                             for p in self.point_at],
                "iteration_time_s": self.iteration_time_s, "task_time_s": self.task_time_s, "complete": self.complete,
                "utilities": self.utilities, "state": self.state}

    @classmethod
    def from_dict(cls, message: dict) -> Decision:
        """The decision of :meth:`as_dict`'s dictionary (a node's ``~decision`` message)."""
        return cls(message["session"], message["turn"], message["human_action"], message["timed_out"], message["robot_action"],
                   message["says"], message["human_cube"], message["human_slot"], message["robot_cube"], message["robot_slot"],
                   tuple(PointTarget(p["what"], p["x_mm"], p["y_mm"], p["z_mm"]) for p in message["point_at"]),
                   message["iteration_time_s"], message["task_time_s"], message["complete"], message["utilities"], message["state"])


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


class Recorder(Protocol):
    """Where a session is recorded as it happens (:class:`hrcopt.robot.recording.SessionRecorder`,
    ``--record FILE.mcap``): what the loop saw, decided, said and pointed at."""

    def begin(self, loop: RobotLoop) -> None:
        """The session as it begins (before the first turn)."""

    def frame(self, image: Any, state: Any, stamp_s: float) -> None:
        """A camera frame the loop perceived on, the board perceived in it, and when it was
        taken (seconds since the epoch)."""

    def turn_end(self, timed_out: bool) -> None:
        """The human's turn ended (``timed_out``: by the turn limit)."""

    def move(self, move: Move) -> None: ...

    def decision(self, decision: Decision, turn: dict) -> None:
        """A decision and the turn the study recorded with it."""

    def say(self, text: str) -> None: ...

    def point(self, target: PointTarget) -> None: ...

    def close(self) -> None: ...


class RecordedRobot:
    """``robot``, with what it says and points at written to ``recorder`` too."""

    def __init__(self, robot: Robot, recorder: Recorder) -> None:
        self.robot, self.recorder = robot, recorder

    def say(self, text: str) -> None:
        self.recorder.say(text)
        self.robot.say(text)

    def act(self, decision: Decision) -> None:
        for target in decision.point_at:
            self.recorder.point(target)
        self.recorder.say(decision.says)
        self.robot.act(decision)

    def close(self) -> None:
        self.robot.close()


class Source(Protocol):
    """Where the loop learns what the human did (:mod:`hrcopt.robot.sources`)."""

    def check(self, loop: RobotLoop) -> None:
        """Refuse (RobotLoopError) a session this source cannot see."""

    def begin(self, loop: RobotLoop) -> None:
        """Before the first turn (the camera: the board shows the session's position)."""

    def next_move(self, loop: RobotLoop) -> Move:
        """The human's move at the end of their turn: a move the study can record (a source
        says what it cannot use, and waits for the next); RobotLoopError when it can give none."""

    def targets(self, turn: dict) -> tuple[PointTarget, ...]:
        """Where the robot points for the recorded ``turn`` (none without a board)."""

    def after(self, loop: RobotLoop, decision: Decision) -> None:
        """The robot has acted (the camera: look until its instruction is carried out)."""

    def close(self) -> None: ...


@dataclass
class RobotLoop:
    """The steps of the robot's turn over one study session (Fig. S1): ``source`` says what the
    human did, the study records the turn and decides, ``robot`` carries it out; ``recorder``
    (optional) records the session as it happens (what the source saw, each move and decision,
    what the robot said and pointed at), the one place every robot loop (``robot run``, the ROS
    nodes) records through."""

    study: Study
    session_id: str
    source: Source
    robot: Robot
    decisions: list[Decision] = field(default_factory=list)
    recorder: Recorder | None = None

    def __post_init__(self) -> None:
        self.source.check(self)
        if self.recorder is not None:
            self.robot = RecordedRobot(self.robot, self.recorder)

    def saw(self, image: Any, state: Any, stamp_s: float) -> None:
        """The source perceived ``state`` in the camera frame ``image`` taken at ``stamp_s``
        (recorded)."""
        if self.recorder is not None:
            self.recorder.frame(image, state, stamp_s)

    def turn_ended(self, timed_out: bool) -> None:
        """The human's turn ended, by the turn limit when ``timed_out`` (recorded)."""
        if self.recorder is not None:
            self.recorder.turn_end(timed_out)

    # -- what the session says ----------------------------------------------------------------
    @property
    def play(self) -> Any:
        """What the session plays (:mod:`hrcopt.study.plays`): the puzzle, or a task."""
        return self.study.play_of(self.study.session_row(self.session_id))

    @property
    def position(self) -> Any:
        """The position as the study has it (after the last human move and the robot's answer):
        the puzzle's board, or the task's state."""
        row = self.study.session_row(self.session_id)
        return self.study.play_of(row).position(row)

    @property
    def finished(self) -> bool:
        return self.study.session_row(self.session_id)["status"] == "finished"

    @property
    def turn_limit_s(self) -> float:
        return float(self.study.session_row(self.session_id)["turn_limit_s"])

    def start(self) -> None:
        """Start (or resume) the session in the study."""
        self.study.start(self.session_id)

    def begin_human_turn(self) -> None:
        """The robot's turn is over: the human's clock starts now."""
        self.study.begin_turn(self.session_id)

    # -- the robot's turn ------------------------------------------------------------------------
    def play_move(self, move: Move) -> Decision:
        """Record the human's ``move`` with the robot's decision (the study's turn), and carry
        the decision out."""
        # a turn the source left to the clock lasted the turn limit (the study's clock does not judge the source's)
        duration_s = self.turn_limit_s if move.timed_out and move.duration_s is None else move.duration_s
        result = self.study.play_turn(self.session_id, move.cube, move.slot, action=move.action, timeout=move.timed_out,
                                      duration_s=duration_s)
        turn, session = result.turn, result.state
        complete = session["status"] == "finished"
        play = self.play
        says = turn["robot_says"] if turn["robot_action"] is not None else self.complete_sentence(play)
        state = None if isinstance(play, PuzzlePlay) else play.record(play.position(self.study.session_row(self.session_id)))["state"]
        decision = Decision(self.session_id, turn["k"], turn["human_action"], turn["timed_out"], turn["robot_action"], says,
                            turn["cube"], turn["slot"], turn["robot_cube"], turn["robot_slot"], self.source.targets(turn),
                            turn["iteration_time_s"], session["task_time_s"], complete, turn["utilities"], state)
        self.decisions.append(decision)
        if self.recorder is not None:
            self.recorder.move(move)
            self.recorder.decision(decision, self.study.store.turns(self.session_id)[-1])
        self.robot.act(decision)
        return decision

    @staticmethod
    def complete_sentence(play: Any) -> str:
        return "The puzzle is complete." if isinstance(play, PuzzlePlay) else "The task is complete."

    def run(self, on_decision: Callable[[Decision], None] | None = None) -> list[Decision]:
        """Play the session to its end: the source's first look; then each iteration the
        human's clock starts, the source gives the human's move, the study records it with the
        robot's decision, the robot acts, and the source looks at what follows (on the puzzle,
        until the robot's instruction is carried out). Returns the decisions; a session that
        cannot go on raises :class:`RobotLoopError` and stays open. The recorder, if any, is
        closed at the end, also when the session stops (what it recorded is kept)."""
        self.start()
        try:
            if self.recorder is not None:
                self.recorder.begin(self)
            self.source.begin(self)
            while not self.finished:
                self.begin_human_turn()
                decision = self.play_move(self.source.next_move(self))
                if on_decision is not None:
                    on_decision(decision)
                self.source.after(self, decision)
                if decision.complete and decision.robot_action is not None:
                    self.robot.say(self.complete_sentence(self.play))
        finally:
            if self.recorder is not None:
                self.recorder.close()
        return self.decisions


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
        if result.state["status"] != "finished":
            study.begin_turn(session_id)  # the robot's instruction is carried out: the human's turn starts now
    return boards

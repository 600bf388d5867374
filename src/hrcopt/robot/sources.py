"""Where the robot loop (:mod:`hrcopt.robot.loop`) learns what the human did, at the level a task
supports:

* :class:`BoardCamera`: the puzzle's board through a camera (Supplementary Sec. 2, Fig. S1):
  the ArUco perceiver gives the board, the puzzle's move rules the human's action (Eq. 10);
  the robot points at what it names and looks until its instruction is carried out;
* :class:`JsonSource`: JSON lines (a file, a pipe, a ROS topic) for a task without a camera:
  each line gives the human's action by name, or the task's state as seen after it (units done
  and flags, the task's JSON form, :func:`hrcopt.core.task.write_state`), from which the
  action is found by the task's own dynamics (:func:`actions_giving`);
* :class:`TypedSource`: the human's action typed by the experimenter, turn by turn.

A move a source cannot use (not a move of the game, a state no action gives) is said by the
robot and not recorded; the source then waits for the next.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TextIO

from hrcopt.core.task import write_state
from hrcopt.errors import InvalidDurationError
from hrcopt.robot.camera import Camera
from hrcopt.robot.loop import Decision, Move, PointTarget, RobotLoop, RobotLoopError
from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, Perceiver, PerceptionError, PuzzleState, Settling, identify_action
from hrcopt.study.plays import PuzzlePlay
from hrcopt.study.session import given_seconds
from hrcopt.tasks.assembly.moves import HumanAction, InvalidMoveError

#: how often the robot says what it waits for again (its instruction, the board to put back or to
#: set up, a clear view of the board) before it goes on
MAX_REMINDERS = 3
#: a look takes at most the frames a settled board needs and MAX_RETAKES - 1 more (without a settle
#: rule: MAX_RETAKES frames); a look that does not settle ends, and the robot asks for a clear view
MAX_RETAKES = 5
#: the seconds the robot gives the human to carry out what it asked before it looks (and between
#: two reminders), and between two frames of a look: ``robot run``'s and the ROS nodes'
INSTRUCTION_WAIT_S, RECAPTURE_S = 5.0, 0.5
#: the keys of a JSON line
LINE_KEYS = ("action", "state", "cube", "slot", "duration_s", "timed_out")


def _placed(board: Any) -> str:
    return ", ".join(f"{c} in {s}" for s, c in board.positions) or "no cube on the board"


class BoardCamera:
    """The puzzle's board seen by ``camera`` through ``perceiver`` (Fig. S1). The human's turn
    ends when ``wait_for_turn_end(limit)`` returns (False: the limit ran out, the 20 s turn of
    Sec. 5.3.1). The robot decides only on a settled board (:class:`hrcopt.robot.perception.Settling`):
    a look takes frames ``recapture_s`` apart (each timed by ``clock``) until the board is seen
    the same, exact, in ``min_frames`` consecutive frames over ``settle_s``; a look that does
    not settle within :data:`MAX_RETAKES` - 1 frames more than it needs ends unsettled, the robot
    asks for a clear view and looks again. After an instruction it waits ``instruction_wait_s``,
    then looks until the settled board shows it carried out, saying it again up to
    :data:`MAX_REMINDERS` times, ``instruction_wait_s`` apart. The robot is patient but never
    stuck: a board it cannot see settled, or not put back after an illegal move, is recorded as
    the human's pass (Eq. 10's w) and the session goes on; nothing it did not see is recorded."""

    def __init__(self, camera: Camera, perceiver: Perceiver, wait_for_turn_end: Callable[[float], bool], *,
                 pause: Callable[[float], None] = time.sleep, clock: Callable[[], float] = time.time,
                 recapture_s: float = RECAPTURE_S, instruction_wait_s: float = INSTRUCTION_WAIT_S,
                 settle_s: float = SETTLE_S, min_frames: int = MIN_FRAMES) -> None:
        Settling(settle_s, min_frames)  # the parameters, checked
        if settle_s > 0 and not recapture_s > 0:
            raise PerceptionError(f"frames of a look must be apart in time to span settle {settle_s:g} s: recapture must be "
                                  f"more than 0 s, got {recapture_s!r}")
        self.camera, self.perceiver, self.wait_for_turn_end = camera, perceiver, wait_for_turn_end
        self.pause, self.clock, self.recapture_s, self.instruction_wait_s = pause, clock, recapture_s, instruction_wait_s
        self.settle_s, self.min_frames = settle_s, min_frames
        #: the frames a look takes at most: those that span the settle time, and MAX_RETAKES - 1 more
        self.look_frames = max(min_frames, 1 + (math.ceil(settle_s / recapture_s - 1e-9) if settle_s > 0 else 0)) + MAX_RETAKES - 1
        self.layout = perceiver.layout
        self.seen: PuzzleState | None = None

    def check(self, loop: RobotLoop) -> None:
        play = loop.play
        if not isinstance(play, PuzzlePlay):
            raise RobotLoopError(f"session {loop.session_id} plays task {play.name!r}, which has no board for a camera to see; "
                                 "give what the human did as JSON lines (--source json:FILE)")
        if self.layout.puzzle.id != play.puzzle.id:
            raise RobotLoopError(f"the perceiver's board is {self.layout.puzzle.id!r}, the session's puzzle {play.puzzle.id!r}")

    def frame(self, loop: RobotLoop) -> tuple[PuzzleState, float]:
        """The board perceived in the camera's next frame and the frame's time (both told to the
        loop's recorder)."""
        image = self.camera.capture()
        stamp_s = self.clock()
        state = self.perceiver.perceive(image)
        loop.saw(image, state, stamp_s)
        return state, stamp_s

    def look(self, loop: RobotLoop) -> PuzzleState | None:
        """Frames ``recapture_s`` apart until the board settles, at most :attr:`look_frames`:
        the settled board, or None when it did not settle."""
        settling = Settling(self.settle_s, self.min_frames)
        for k in range(self.look_frames):
            if k:
                self.pause(self.recapture_s)
            settled = settling.add(*self.frame(loop))
            if settled is not None:
                return settled
        return None

    def begin(self, loop: RobotLoop) -> None:
        """Ask for the session's board; a board not set up is seen at the end of the first turn
        (put back, or the turn is a pass)."""
        self._wait_until_expected(loop, "Please set up the board: {board}.")

    def next_move(self, loop: RobotLoop) -> Move:
        """Wait for the end of the human's turn, perceive the board (taking it again while it
        is unclear, then asking once for a clear view), and identify the human's action
        (Eq. 10); a move that is not one of the game is said, the board put back, and the
        human's turn starts again. A board still unclear, or not put back, is the human's pass."""
        while True:
            timed_out = not self.wait_for_turn_end(loop.turn_limit_s)
            loop.turn_ended(timed_out)
            state = self.look(loop)
            if state is None:
                loop.robot.say("I cannot see the board well. Please keep the cubes in view and your hands off the board.")
                state = self.look(loop)
            if state is None:
                loop.robot.say("I still cannot see the board: I count this turn as a pass.")
                return Move()
            human = identify_action(loop.position, state, self.layout.puzzle)
            if human.legal:
                self.seen = state
                return Move(human.cube, human.slot, timed_out=timed_out and human.action == "w")
            loop.robot.say(self.illegal_notice(loop, human))
            if not self._wait_until_expected(loop, "Please put the board back as it was: {board}."):
                loop.robot.say("The board is not as it was: I count this turn as a pass.")
                return Move()
            loop.begin_human_turn()

    def illegal_notice(self, loop: RobotLoop, human: HumanAction) -> str:
        return f"That is not a legal move: {human.reason}. Please put the board back as it was: {_placed(loop.position)}."

    def targets(self, turn: dict) -> tuple[PointTarget, ...]:
        """The cube to place where the camera saw it (A_{r,g}), then the slot it names, at the
        cubes' top for a cube to take off (A_{r,c})."""
        if turn["robot_cube"] is None:
            return ()
        cube, slot = turn["robot_cube"], turn["robot_slot"]
        points: list[PointTarget] = []
        sighting = next((s for s in self.seen.sightings if s.cube == cube), None) if self.seen is not None else None
        if turn["robot_action"] == "g" and sighting is not None:
            points.append(PointTarget(f"cube {cube}", sighting.x_mm, sighting.y_mm, self.layout.cube_mm))
        x, y = self.layout.slots[slot]
        points.append(PointTarget(f"slot {slot}", x, y, self.layout.cube_mm if turn["robot_action"] == "c" else 0.0))
        return tuple(points)

    def after(self, loop: RobotLoop, decision: Decision) -> None:
        """Look until the robot's instruction is carried out (Sec. 5.3.1: the human moves the
        cube); one still not carried out after the reminders is seen at the end of the next turn
        (put back, or the turn is a pass)."""
        if decision.robot_action in ("g", "c") and decision.robot_cube is not None:
            self.pause(self.instruction_wait_s)
            self._wait_until_expected(loop, decision.says)

    def _wait_until_expected(self, loop: RobotLoop, sentence: str) -> bool:
        """Look until the settled board shows the study's position; say ``sentence`` again each
        time it does not (``{board}`` is the expected board), at most ``MAX_REMINDERS`` times,
        ``instruction_wait_s`` apart. Whether the board came to show it."""
        for reminder in range(MAX_REMINDERS + 1):
            if reminder:
                loop.robot.say(sentence.format(board=_placed(loop.position)))
                self.pause(self.instruction_wait_s)
            state = self.look(loop)
            if state is not None and state.by_slot == loop.position.by_slot:
                return True
        return False

    def close(self) -> None:
        self.camera.close()


def _same_kind(expected: Any, value: Any) -> bool:
    """Whether ``value`` is a JSON value of the kind of ``expected`` (true/false, a number, a name)."""
    if isinstance(expected, bool) or isinstance(value, bool):
        return isinstance(expected, bool) and isinstance(value, bool)
    if isinstance(expected, int | float):
        return isinstance(value, int | float)
    return isinstance(value, type(expected))


def actions_giving(task: Any, state: Any, agent: int, seen: Mapping[str, Any]) -> tuple[tuple[str, ...], dict[str, dict]]:
    """The legal actions of ``agent`` in ``state`` whose effect is the state ``seen`` (the task's
    JSON form, :func:`hrcopt.core.task.write_state`; a key left out has its value in the initial
    state), found by the task's own dynamics (``State.apply``); and what each legal action gives.
    A key the task's states do not have, or a value of another type, raises RobotLoopError."""
    initial = write_state(task, task.initial_state())
    unknown = [k for k in seen if k not in initial]
    if unknown:
        raise RobotLoopError(f"unknown key {unknown[0]!r} in a state of task {task.name!r}; expected {', '.join(initial)}")
    for key, value in seen.items():
        if not _same_kind(initial[key], value):
            kind = "true or false" if isinstance(initial[key], bool) else "a number" if isinstance(initial[key], int | float) else "a name"
            raise RobotLoopError(f"{key} must be {kind} in a state of task {task.name!r}, got {json.dumps(value)}")
    wanted = {**initial, **seen}
    gives = {a: write_state(task, state.apply(agent, a)) for a in state.legal_actions(agent)}
    return tuple(a for a, doc in gives.items() if doc == wanted), gives


class JsonSource:
    """What the human did, as JSON lines (``--source json:FILE``; ``json:-`` reads them from
    stdin, piped from another program): each line one object, one human turn:

    * ``{"action": "fasten"}``: the human's action by name (a task);
    * ``{"state": {"done": 1, "tool_ready": false, "misaligned": false}}``: the task's state as
      seen after the human's action; the action is the one whose effect it is
      (:func:`actions_giving`);
    * ``{"cube": "orange", "slot": "B"}``, ``{}`` (a pass): a move on the puzzle;
    * ``"duration_s": 8.5`` beside any of them: how long the human's turn took, as the log
      measured it (without it, the study's clock measures the turn: reading a file takes no
      time); over the turn limit it is a turn left to the clock;
    * ``"timed_out": true`` alone: the turn was left to the clock.

    Blank lines are skipped. A line that is not such an object stops the loop with an error
    naming the line (the turns recorded before it stay, the session stays open and resumes with
    the lines that follow); a live source (``refused`` given: typed lines, a ROS topic) says
    what is wrong through ``refused`` and reads the next line instead. An action that is not
    legal now, or a state that no action gives, is said by the robot and not recorded.
    ``resume``: how the user resumes a session whose lines ended (the command line's
    ``--session``)."""

    def __init__(self, lines: Iterable[str], name: str, refused: Callable[[str], None] | None = None, *,
                 resume: str = "--session") -> None:
        self.lines, self.name, self.refused, self.resume = lines, name, refused, resume
        self.line = 0
        self._lines: Iterator[str] = iter(lines)

    @classmethod
    def open(cls, where: str) -> JsonSource:
        """``-`` (stdin) or a file of JSON lines."""
        if where == "-":
            return cls(sys.stdin, "stdin")
        path = Path(where)
        try:
            return cls(path.open(encoding="utf-8"), str(path))
        except OSError as exc:
            raise RobotLoopError(f"cannot read the JSON lines {where!r}: {exc.strerror}") from None

    def check(self, loop: RobotLoop) -> None:
        """Any session: a puzzle's moves or a task's."""

    def begin(self, loop: RobotLoop) -> None:
        pass

    def ask(self, loop: RobotLoop) -> None:
        """Before each line is read (a typed source asks for it)."""

    def parse(self, text: str, loop: RobotLoop) -> Any:
        """The object a line gives."""
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise RobotLoopError(f"expected a JSON object, got {text[:60]!r} ({exc.msg})") from None

    def _text(self, loop: RobotLoop) -> str | None:
        """The next line that is not blank (None at the end of the input)."""
        while True:
            self.ask(loop)
            raw = next(self._lines, None)
            if raw is None:
                return None
            self.line += 1
            if raw.strip():
                return raw.strip()

    def _move(self, loop: RobotLoop, doc: Any) -> Move | str:
        """The move a line's object gives, or what the robot says when it gives none."""
        if not isinstance(doc, dict):
            raise RobotLoopError(f"expected a JSON object, got {type(doc).__name__}")
        unknown = [k for k in doc if k not in LINE_KEYS]
        if unknown:
            raise RobotLoopError(f"unknown key {unknown[0]!r}; expected {', '.join(LINE_KEYS)}")
        timed_out = doc.get("timed_out", False)
        if not isinstance(timed_out, bool):
            raise RobotLoopError(f"timed_out must be true or false, got {json.dumps(timed_out)}")
        given = [k for k in ("action", "state", "cube", "slot", "duration_s") if doc.get(k) is not None]
        if timed_out:
            if given:
                raise RobotLoopError(f"a turn left to the clock gives nothing else, got {', '.join(given)}")
            return Move(timed_out=True)
        duration = doc.get("duration_s")
        if duration is not None and (isinstance(duration, bool) or not isinstance(duration, int | float)):
            raise RobotLoopError(f"duration_s must be a number of seconds, got {json.dumps(duration)}")
        try:
            duration = given_seconds(duration, "duration_s")
        except InvalidDurationError as exc:
            raise RobotLoopError(str(exc)) from None
        given = [k for k in given if k != "duration_s"]
        play = loop.play
        if isinstance(play, PuzzlePlay):
            if "action" in given or "state" in given:
                raise RobotLoopError(f"a move on the puzzle is a cube and a slot (neither: a pass), got {', '.join(given)}")
            cube, slot = doc.get("cube"), doc.get("slot")
            try:
                loop.position.classify(cube, slot)
            except InvalidMoveError as exc:
                return f"That is not a legal move: {exc}."
            return Move(cube, slot, duration_s=duration)
        if "cube" in given or "slot" in given or len(given) != 1:
            raise RobotLoopError(f"a turn of task {play.name!r} gives the human's action or the state after it, "
                                 f"got {', '.join(given) or 'neither'}")
        state = loop.position
        legal = play.human_legal(state)
        if "action" in given:
            action = doc["action"]
            if action in legal:
                return Move(action=action, duration_s=duration)
            return f"That is not a legal move now: {action!r}; possible: {', '.join(legal)}."
        seen = doc["state"]
        if not isinstance(seen, dict):
            raise RobotLoopError(f"state must be a JSON object of the task's units and flags, got {json.dumps(seen)}")
        found, gives = actions_giving(play.task, state, 0, seen)
        if len(found) == 1:
            return Move(action=found[0], duration_s=duration)
        if found:
            return f"I cannot tell which you did: {' or '.join(found)} all give this state. Please say which."
        options = "; ".join(f"{a} gives {json.dumps(d)}" for a, d in gives.items())
        return f"That state is not what any of your actions gives now ({options})."

    def next_move(self, loop: RobotLoop) -> Move:
        while True:
            text = self._text(loop)
            if text is None:
                raise RobotLoopError(f"{self.name} ended after line {self.line}; session {loop.session_id} stays open "
                                     f"(resume it with {self.resume})")
            try:
                move = self._move(loop, self.parse(text, loop))
            except RobotLoopError as exc:
                error = RobotLoopError(f"{self.name} line {self.line}: {exc}")
                if self.refused is None:
                    raise error from None
                self.refused(f"{error}; not recorded")
                continue
            if isinstance(move, Move):
                return move
            loop.robot.say(move)

    def unread(self) -> int:
        """The lines left after the session's end that are not blank (read to the end)."""
        return sum(1 for raw in self._lines if raw.strip())

    def targets(self, turn: dict) -> tuple[PointTarget, ...]:
        return ()

    def after(self, loop: RobotLoop, decision: Decision) -> None:
        pass

    def close(self) -> None:
        close = getattr(self.lines, "close", None)
        if self.lines is not sys.stdin and close is not None:
            close()


#: what the experimenter types for a turn left to the clock, and for a pass on the puzzle
TYPED_TIMEOUT, TYPED_PASS = "timeout", "pass"


class TypedSource(JsonSource):
    """The human's action typed by the experimenter at the end of each turn (``--source typed``):
    the task's action by name (``fasten``), on the puzzle the cube and the slot (``orange B``) or
    ``pass``; ``timeout`` for a turn left to the clock. Each turn is asked for on ``prompt`` with
    the human's possible actions; the study's clock measures the turn (typed after the turn
    limit, it is a turn left to the clock). A line it cannot use is said on ``prompt`` and asked
    again: nothing is recorded for it."""

    def __init__(self, lines: Iterable[str] | None = None, prompt: TextIO | None = None) -> None:
        self.prompt = prompt if prompt is not None else sys.stderr
        super().__init__(sys.stdin if lines is None else lines, "typed",
                         refused=lambda text: print(text, file=self.prompt, flush=True))

    def ask(self, loop: RobotLoop) -> None:
        play, k = loop.play, len(loop.study.store.turns(loop.session_id)) + 1
        if isinstance(play, PuzzlePlay):
            what = f"the human's move (CUBE SLOT, {TYPED_PASS} or {TYPED_TIMEOUT})"
        else:
            what = f"{play.human.name}'s action ({', '.join(play.human_legal(loop.position))} or {TYPED_TIMEOUT})"
        print(f"turn {k}, {what} within {loop.turn_limit_s:g} s:", file=self.prompt, flush=True)

    def parse(self, text: str, loop: RobotLoop) -> dict:
        words, play = text.split(), loop.play
        if words == [TYPED_TIMEOUT]:
            return {"timed_out": True}
        if isinstance(play, PuzzlePlay):
            if words == [TYPED_PASS]:
                return {}
            if len(words) == 2:
                return {"cube": words[0], "slot": words[1]}
            raise RobotLoopError(f"expected a cube and a slot (blue A), {TYPED_PASS} or {TYPED_TIMEOUT}, got {text[:60]!r}")
        if len(words) == 1:
            return {"action": words[0]}
        raise RobotLoopError(f"expected one of {play.human.name}'s actions ({', '.join(a.name for a in play.human.actions)}) "
                             f"or {TYPED_TIMEOUT}, got {text[:60]!r}")

"""A robot session recorded as MCAP, and replayed (Fig. S1's loop, :mod:`hrcopt.robot.loop`).

:class:`SessionRecorder` writes what one session of the robot loop saw, decided, said and
pointed at, as it happens (``hrcopt robot run --record FILE.mcap``, the ROS nodes' ``record``
parameter), in the field's format: MCAP with the ``ros2`` profile, every message CDR-encoded
under a ``ros2msg`` schema, so that Foxglove and ``ros2 bag`` read it (written with
``mcap-ros2-support``). Its topics (:data:`TOPICS`):

* ``/camera/image_raw/compressed`` (``sensor_msgs/CompressedImage``, PNG): every frame the loop
  perceived on, and only those (the stream decimated to what decided the session); PNG, not
  JPEG, so that a replay perceives the very pixels the loop perceived;
* ``/hrcopt/board`` (``std_msgs/String``, JSON): the board perceived in that frame
  (:meth:`hrcopt.robot.perception.PuzzleState.as_dict`);
* ``/hrcopt/turn_end`` (``std_msgs/String``, JSON ``{"timed_out": ...}``): each end of the
  human's turn the loop waited for (False: the human ended it; True: the turn limit);
* ``/hrcopt/move`` (``std_msgs/String``, JSON): the human's move as the loop gave it to the study;
* ``/hrcopt/decision`` (``std_msgs/String``, JSON, the ROS node's ``~decision``): each decision
  with its utilities (Eq. 12), the cube and slot, the sentence, the accounted times;
* ``/hrcopt/say`` (``std_msgs/String``): every sentence the robot said;
* ``/hrcopt/point_at`` (``geometry_msgs/PointStamped``, frame ``board``, metres): every point
  the robot pointed at (the cube, then the slot, in the board frame of
  :mod:`hrcopt.robot.board`);
* ``/hrcopt/turns`` (``std_msgs/String``, JSON, the node's ``~turns``): each recorded turn as
  the study database stores it.

The board, the decision and the turn are ``std_msgs/String`` with a JSON payload (the ROS
node's own messages, one schema every reader knows) rather than messages of a package no
reader has. The metadata record ``hrcopt.session`` holds the session as it was when the
recording began (its database row and the turns already recorded), the perceiver's camera
calibration and the camera source's settle rule: what :func:`replay` needs to play it again;
each frame's header is stamped with when it was taken.

:func:`replay` plays a recording again through perception and the decision path (a fresh
in-memory study holding the session as it began, the recorded frames as the camera and their
stamps as the settle rule's clock, the recorded turn ends and human turn durations as the
clock) and compares every decision with the recorded one: a regression test on recorded sessions (``hrcopt robot replay FILE.mcap``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.loop import Decision, Move, PointTarget, RobotLoop, RobotLoopError

#: the camera topic of the recorded frames (image_transport's name of a compressed stream)
IMAGE_TOPIC = "/camera/image_raw/compressed"
#: the metadata record of the session as it began
METADATA = "hrcopt.session"
#: the camera source's settle rule and time between frames, recorded for the replay
#: (:class:`hrcopt.robot.sources.BoardCamera`)
SETTLE_FIELDS = ("settle_s", "min_frames", "recapture_s")

_HEADER = """std_msgs/Header header
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""
#: the ros2msg schemas of the recorded types (a type's fields, then the types it uses)
SCHEMAS = {
    "std_msgs/msg/String": "string data",
    "sensor_msgs/msg/CompressedImage": _HEADER.replace("std_msgs/Header header", "std_msgs/Header header\nstring format\nuint8[] data", 1),
    "geometry_msgs/msg/PointStamped": _HEADER.replace("std_msgs/Header header", "std_msgs/Header header\ngeometry_msgs/Point point", 1)
    + "\n================================================================================\nMSG: geometry_msgs/Point\n"
      "float64 x\nfloat64 y\nfloat64 z",
}
#: the recorded topics and their types
TOPICS = {
    IMAGE_TOPIC: "sensor_msgs/msg/CompressedImage",
    "/hrcopt/board": "std_msgs/msg/String",
    "/hrcopt/turn_end": "std_msgs/msg/String",
    "/hrcopt/move": "std_msgs/msg/String",
    "/hrcopt/decision": "std_msgs/msg/String",
    "/hrcopt/say": "std_msgs/msg/String",
    "/hrcopt/point_at": "geometry_msgs/msg/PointStamped",
    "/hrcopt/turns": "std_msgs/msg/String",
}


class RecordingError(HrcoptError):
    """A recording that cannot be written, read or replayed."""


class RecordingEnded(RobotLoopError):
    """The replayed loop asked for more than the session recorded (a frame, a turn's end, a
    move): the recording ends there (a session stopped, or one that differs)."""


def _json(value: Any) -> str:
    return json.dumps(value, default=str, allow_nan=False)


def _stamp(ns: int, frame_id: str) -> dict:
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": frame_id}


class SessionRecorder:
    """Writes one session of the robot loop to ``path`` (MCAP, the module's doc). The file is
    written beside ``path`` as the session goes and renamed to ``path`` when the recorder is
    closed, also when the session stops on an error (what was recorded is kept); ``path``
    never holds a half-written recording."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise RecordingError(f"a recording is an MCAP file: expected FILE.mcap, got {str(path)!r}")
        if self.path.is_dir():
            raise RecordingError(f"{str(path)!r} is a folder; expected FILE.mcap")
        self._writer: Any = None

    def _write(self, topic: str, message: dict, stamp_ns: int | None = None) -> None:
        ns = time.time_ns()
        if "header" in message:
            message["header"] = _stamp(ns if stamp_ns is None else stamp_ns, message["header"])
        self._writer.write_message(topic, self._schemas[TOPICS[topic]], message, log_time=ns, publish_time=ns)

    def _text(self, topic: str, text: str) -> None:
        self._write(topic, {"data": text})

    # -- what the loop tells it ----------------------------------------------------------------
    def begin(self, loop: RobotLoop) -> None:
        """Start the file with the session as it begins: its row, the turns already recorded,
        the perceiver's calibration, the camera source's settle rule and time between frames."""
        from mcap_ros2.writer import Writer

        from hrcopt.files import GrowingFile

        self._file = GrowingFile(self.path)
        self._stream = self._file.tmp.open("wb")
        self._writer = Writer(self._stream)
        self._schemas = {name: self._writer.register_msgdef(name, text) for name, text in SCHEMAS.items()}
        perceiver = getattr(loop.source, "perceiver", None)
        calibration = getattr(perceiver, "calibration", None)
        store, row = loop.study.store, loop.study.session_row(loop.session_id)
        self._writer.add_metadata(METADATA, {
            "session": _json(row["id"]),
            "rows": _json({"puzzles": store.query("SELECT * FROM puzzles WHERE id = ?", (row["puzzle_id"],)),
                           "participants": [store.participant(row["participant_id"])], "sessions": [row],
                           "turns": store.turns(loop.session_id)}),
            "calibration": _json(None if calibration is None else calibration.as_dict()),
            "focal_px": _json(getattr(perceiver, "focal_px", None)),
            "settle": _json({name: getattr(loop.source, name) for name in SETTLE_FIELDS if hasattr(loop.source, name)}),
        })

    def frame(self, image: np.ndarray, state: Any, stamp_s: float) -> None:
        """A frame the loop perceived on (its header stamped with when it was taken), and the
        board it perceived."""
        import cv2

        ok, data = cv2.imencode(".png", image)
        if not ok:
            raise RecordingError(f"a {image.shape} frame could not be encoded as PNG")
        self._write(IMAGE_TOPIC, {"header": "camera", "format": "png", "data": data.tobytes()}, round(stamp_s * 1e9))
        self._text("/hrcopt/board", _json(state.as_dict()))

    def turn_end(self, timed_out: bool) -> None:
        self._text("/hrcopt/turn_end", _json({"timed_out": timed_out}))

    def move(self, move: Move) -> None:
        self._text("/hrcopt/move", _json({"cube": move.cube, "slot": move.slot, "action": move.action,
                                          "timed_out": move.timed_out, "duration_s": move.duration_s}))

    def decision(self, decision: Decision, turn: Mapping) -> None:
        """A decision and the turn the study recorded with it."""
        self._text("/hrcopt/decision", _json(decision.as_dict()))
        self._text("/hrcopt/turns", _json(dict(turn)))

    def say(self, text: str) -> None:
        self._text("/hrcopt/say", text)

    def point(self, target: PointTarget) -> None:
        self._write("/hrcopt/point_at", {"header": "board", "point": {"x": target.x_mm / 1000, "y": target.y_mm / 1000,
                                                                       "z": target.z_mm / 1000}})

    def close(self) -> None:
        """Finish the MCAP file (its summary and index) and put it at ``path``."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.finish()
            self._stream.close()
        except BaseException:
            self._stream.close()
            self._file.discard()
            raise
        self._file.keep()


# -- reading -----------------------------------------------------------------------------------------
@dataclass
class Recording:
    """What :func:`read_recording` gives: the session's metadata and each topic's messages in
    order (a string's text, a frame as a BGR array, a point as (x, y, z) m)."""

    metadata: dict[str, Any]
    messages: dict[str, list[Any]] = field(default_factory=dict)
    #: when each frame on the camera topic was taken (its header's stamp, seconds)
    frame_stamps_s: list[float] = field(default_factory=list)

    def of(self, topic: str) -> list[Any]:
        return self.messages.get(topic, [])

    def documents(self, topic: str) -> list[Any]:
        return [json.loads(text) for text in self.of(topic)]


def read_recording(path: str | Path) -> Recording:
    """The recording at ``path`` (read with ``mcap`` and ``mcap-ros2-support``'s decoder)."""
    import cv2
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    source = Path(path)
    if not source.is_file():
        raise RecordingError(f"no recording at {str(path)!r}; expected an MCAP file written with --record")
    try:
        with source.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            found = {m.name: m.metadata for m in reader.iter_metadata()}
            if METADATA not in found:
                raise RecordingError(f"{path}: no {METADATA!r} metadata; expected a recording of hrcopt robot run --record")
            recording = Recording({k: json.loads(v) for k, v in found[METADATA].items()})
            for _schema, channel, _message, decoded in reader.iter_decoded_messages(log_time_order=True):
                if channel.topic == IMAGE_TOPIC:
                    value: Any = cv2.imdecode(np.frombuffer(bytes(decoded.data), np.uint8), cv2.IMREAD_COLOR)
                    if value is None:
                        raise RecordingError(f"{path}: a frame on {IMAGE_TOPIC} ({decoded.format}) could not be decoded")
                    recording.frame_stamps_s.append(decoded.header.stamp.sec + decoded.header.stamp.nanosec / 1e9)
                elif channel.topic == "/hrcopt/point_at":
                    value = (decoded.point.x, decoded.point.y, decoded.point.z)
                else:
                    value = decoded.data
                recording.messages.setdefault(channel.topic, []).append(value)
    except (McapError, ValueError, KeyError, EOFError) as exc:
        raise RecordingError(f"{path} is not a readable MCAP recording: {exc}") from None
    return recording


# -- replaying -----------------------------------------------------------------------------------------
class RecordedFrames:
    """A camera giving the recorded frames, one per capture; its ``clock`` is the time the
    frame last given was taken."""

    def __init__(self, frames: list[np.ndarray], stamps_s: list[float]) -> None:
        self.frames: Iterator[tuple[np.ndarray, float]] = iter(zip(frames, stamps_s, strict=True))
        self.count = len(frames)
        self.taken_s = 0.0

    def capture(self) -> np.ndarray:
        frame = next(self.frames, None)
        if frame is None:
            raise RecordingEnded(f"the loop asked for more than the {self.count} recorded frames")
        image, self.taken_s = frame
        return image

    def clock(self) -> float:
        return self.taken_s

    def close(self) -> None:
        pass


class RecordedMoves:
    """The recorded moves of a session without a camera (JSON lines, typed), one a turn."""

    def __init__(self, moves: list[dict]) -> None:
        self.moves = iter(moves)

    def check(self, loop: RobotLoop) -> None:
        pass

    def begin(self, loop: RobotLoop) -> None:
        pass

    def next_move(self, loop: RobotLoop) -> Move:
        doc = next(self.moves, None)
        if doc is None:
            raise RecordingEnded("the loop asked for more moves than were recorded")
        return Move(doc["cube"], doc["slot"], doc["action"], doc["timed_out"], doc["duration_s"])

    def targets(self, turn: dict) -> tuple[PointTarget, ...]:
        return ()

    def after(self, loop: RobotLoop, decision: Decision) -> None:
        pass

    def close(self) -> None:
        pass


class RecordedClock:
    """A source whose human turns take the recorded time: each move of ``inner`` is given the
    duration and the timeout the study recorded for its turn (the study's clock of the recorded
    session), so that the replayed study accounts the turn as the recorded one did."""

    def __init__(self, inner: Any, turns: list[dict]) -> None:
        self.inner, self.turns = inner, {t["k"]: t for t in turns}

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def next_move(self, loop: RobotLoop) -> Move:
        move = self.inner.next_move(loop)
        turn = self.turns.get(len(loop.study.store.turns(loop.session_id)) + 1)
        if turn is None:
            return move
        return replace(move, duration_s=turn["human_duration_s"], timed_out=move.timed_out or bool(turn["timed_out"]))


class QuietRobot:
    """The replay's robot: it does nothing (what it says is compared through the decisions)."""

    def say(self, text: str) -> None:
        pass

    def act(self, decision: Decision) -> None:
        pass

    def close(self) -> None:
        pass


#: the fields of a decision a replay compares (the session id differs: the replay's own study)
COMPARED = ("turn", "human_action", "human_cube", "human_slot", "timed_out", "robot_action", "robot_cube", "robot_slot", "says",
            "point_at", "iteration_time_s", "task_time_s", "complete", "utilities", "state")


@dataclass(frozen=True)
class ReplayResult:
    """The recorded and the replayed decisions (as :meth:`Decision.as_dict`), each difference
    in words, and why the replay stopped early (None: it played the session to its end)."""

    recorded: list[dict]
    replayed: list[dict]
    differences: list[str]
    stopped: str | None = None

    @property
    def same(self) -> bool:
        return not self.differences


def _differences(recorded: list[dict], replayed: list[dict]) -> list[str]:
    found = []
    for k, (was, now) in enumerate(zip(recorded, replayed, strict=False), start=1):
        changed = [f"{name} {json.dumps(was.get(name))} -> {json.dumps(now.get(name))}" for name in COMPARED
                   if json.loads(_json(was.get(name))) != json.loads(_json(now.get(name)))]
        if changed:
            found.append(f"decision {k} (turn {was.get('turn')}): " + "; ".join(changed))
    if len(recorded) != len(replayed):
        found.append(f"{len(recorded)} decisions recorded, {len(replayed)} replayed")
    return found


def _study_as_it_began(metadata: Mapping) -> tuple[Any, str]:
    """A study in memory holding the recorded session as it began (the rows of its puzzle or
    task, its participant, the session, the turns recorded before)."""
    from hrcopt.study import Study, StudyStore

    tables = ("puzzles", "participants", "sessions", "turns")
    rows = metadata.get("rows")
    if not isinstance(rows, dict) or any(not isinstance(rows.get(t), list) for t in tables) or "session" not in metadata:
        raise RecordingError(f"the recording's {METADATA!r} metadata needs the session and the rows of {', '.join(tables)}")
    study = Study(StudyStore(":memory:"), {})
    with study.store.transaction() as db:
        for table in tables:
            for r in rows[table]:
                db.execute(f"INSERT INTO {table} ({', '.join(r)}) VALUES ({', '.join('?' * len(r))})", tuple(r.values()))
    return study, str(metadata["session"])


def replay(recording: Recording, puzzles: Any = None) -> ReplayResult:
    """Play ``recording`` again (the module's doc): perception on the recorded frames (or the
    recorded moves of a session without a camera), the study's decision (d_{M,S}, Eq. 6 and
    12) on each, compared with every recorded decision."""
    from hrcopt.robot.board import BoardLayout
    from hrcopt.robot.camera import CameraError
    from hrcopt.robot.perception import CameraCalibration, Perceiver
    from hrcopt.robot.sources import BoardCamera
    from hrcopt.study.plays import PuzzlePlay

    study, session = _study_as_it_began(recording.metadata)
    play = study.play_of(study.session_row(session))
    turns = recording.documents("/hrcopt/turns")
    source: Any
    frames = recording.of(IMAGE_TOPIC)
    if frames:
        if not isinstance(play, PuzzlePlay):
            raise RecordingError(f"the recording has camera frames, but its session plays task {play.name!r}")
        calibration = recording.metadata.get("calibration")
        perceiver = Perceiver(BoardLayout.from_puzzle(play.puzzle),
                              None if calibration is None else CameraCalibration.from_dict(calibration, "the recording"),
                              recording.metadata.get("focal_px"))
        ends = iter(recording.documents("/hrcopt/turn_end"))

        def turn_end(_limit: float) -> bool:
            end = next(ends, None)
            if end is None:
                raise RecordingEnded("the loop waited for more turn ends than were recorded")
            return not end["timed_out"]

        camera = RecordedFrames(frames, recording.frame_stamps_s)
        source = BoardCamera(camera, perceiver, turn_end, pause=lambda _s: None, clock=camera.clock,
                             **recording.metadata.get("settle", {}))
    else:
        source = RecordedMoves(recording.documents("/hrcopt/move"))
    loop = RobotLoop(study, session, RecordedClock(source, turns), QuietRobot())
    stopped, ended = None, False
    try:
        loop.run()
    except RecordingEnded as exc:
        stopped, ended = str(exc), True
    except (RobotLoopError, CameraError) as exc:
        stopped = str(exc)
    recorded = recording.documents("/hrcopt/decision")
    replayed = [d.as_dict() for d in loop.decisions]
    differences = _differences(recorded, replayed)
    if stopped is not None and not (ended and len(replayed) == len(recorded)):
        differences.append(f"the replay stopped after {len(replayed)} decisions: {stopped}")
    return ReplayResult(recorded, replayed, differences, stopped)

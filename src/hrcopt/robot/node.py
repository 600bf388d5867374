"""The robot's side of the real experiment as a ROS node (Fig. S1: "Implementation of the
conducted experiments using ROS"): one session of the turn loop (:class:`hrcopt.robot.loop.RobotLoop`)
over a *transport*, ROS 1 (:mod:`hrcopt.robot.ros_node`, ``hrcopt-ros``) or ROS 2
(:mod:`hrcopt.robot.ros2_node`, ``hrcopt-ros2``). The two nodes behave the same; only how a
message is sent, received and a parameter read differs (:class:`Transport`).

On the puzzle, the node subscribes to a camera topic (``sensor_msgs/Image``; with
``image_transport`` ``compressed``, ``sensor_msgs/CompressedImage`` on ``IMAGE_TOPIC/compressed``,
image_transport's name); when the human's turn ends (a ``std_msgs/Empty`` on ``~turn_end``, or
the study's 20 s turn limit) it perceives the board, identifies the human's action, decides with
the case's metric set (d_{M,S}, Eq. 6 and 12, through the study's own turn, so that every turn
is recorded in the study database). A scenario's task (``scenario``: a file with a ``[task]``
table) has no board to perceive: the human's action comes as one JSON line a message on
``~human`` (``std_msgs/String``, the lines of :class:`hrcopt.robot.sources.JsonSource`:
``{"action": "fasten"}``, ``{"state": {...}}``); no line within the turn limit is a turn left to
the clock, and a line it cannot use is refused (``~status``) and not recorded. Either way the
node publishes:

* ``~decision`` (``std_msgs/String``, JSON, latched): the robot's action, the cube and slot to
  point at and where they are on the board (mm), the sentence to say, the accounted times;
* ``~say`` (``std_msgs/String``): every sentence the robot says (speech node, Nao's TTS...);
* ``~turns`` (``std_msgs/String``, JSON, latched): the log of every recorded turn, as stored;
* ``~status`` (``std_msgs/String``, latched): ``human_turn K``, ``robot_turn K``, ``complete``,
  ``refused: ...`` (a line on ``~human`` not recorded), ``error: ...``.

Its parameters are :data:`PARAMETERS` (ROS 1: private, ``_name:=value``; ROS 2: the node's,
``-p name:=value`` or a params file); a parameter the node does not have is refused, naming it.
A node shut down in a session (Ctrl-C) leaves it open, saying how to resume it (exit status 130).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol, cast

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, settle_parameters
from hrcopt.robot.sources import INSTRUCTION_WAIT_S, RECAPTURE_S

#: how long a capture waits for a frame newer than the request
FRAME_TIMEOUT_S = 30.0
#: the exit status of a node shut down in a session (128 + SIGINT, as a shell reports Ctrl-C)
SHUT_DOWN_STATUS = 130
#: the node's name (and so the namespace of its private topics: /hrcopt/decision...)
NODE_NAME = "hrcopt"
#: the node's parameters, their defaults and what they are ("" and None: not given)
PARAMETERS: dict[str, tuple[Any, str]] = {
    "scenario": ("", "a scenario file with a [task] table: the node plays its task (the human's actions on ~human)"),
    "task": ("assembly", "the task (assembly: the printed puzzle)"),
    "puzzle": ("puzzle-2", "the puzzle on the board"),
    "puzzles": ("", "a directory of extra puzzle files"),
    "metric_set": ("", "C1, C2, C3 (default C2), or a scenario's metric set (default the file's)"),
    "human_times": ([20.0, 0.0, 20.0], "accounted human durations g, w, b (s)"),
    "robot_times": ([60.0, 20.0, 60.0], "accounted robot durations g, w, c (s)"),
    "i1": (None, "C3's human model: the probability of a good action"),
    "i2": (None, "C3's human model: the probability of a bad action"),
    "turn_limit": (20.0, "seconds per human turn"),
    "db": ("study.sqlite", "the study database"),
    "session": ("", "an open session of the database to resume"),
    "image_topic": ("camera/image_raw", "the camera topic"),
    "image_transport": ("raw", "raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage on IMAGE_TOPIC/compressed)"),
    "calibration": ("", "a camera calibration file (hrcopt robot calibrate)"),
    "instruction_wait": (INSTRUCTION_WAIT_S, "seconds before the robot looks whether its instruction is carried out, and "
                                             "between two reminders"),
    "recapture": (RECAPTURE_S, "seconds between two frames of a look at the board"),
    "settle": (SETTLE_S, "seconds over which the board must be seen the same, exact, in consecutive frames before the robot "
                         "decides on it"),
    "min_frames": (MIN_FRAMES, "consecutive frames in which the board must be seen the same before the robot decides on it"),
    "record": ("", "an MCAP file to record the session in (hrcopt robot replay plays it again)"),
}
#: an image's encodings and their channels
ENCODINGS = {"bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4, "mono8": 1}
IMAGE_TRANSPORTS = ("raw", "compressed")


class RosUnavailableError(HrcoptError):
    """The ROS client library (rospy, rclpy) cannot be imported."""


class NodeShutDown(HrcoptError):
    """The node was shut down (Ctrl-C, ``rosnode kill``) while it waited; the session stays open."""


def wait_unless_shut_down(transport: Transport, condition: threading.Condition, predicate: Callable[[], bool],
                          timeout_s: float) -> bool:
    """Wait on ``condition`` (held by the caller) until ``predicate()`` or ``timeout_s``:
    whether it came true; :class:`NodeShutDown` when the node shuts down meanwhile."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if transport.is_shutdown():
            raise NodeShutDown("the node was shut down")
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        condition.wait(min(left, 0.2))
    return True


class Transport(Protocol):
    """How a node talks: ROS 1 (rospy) or ROS 2 (rclpy). Topics are of four kinds: ``string``
    (``std_msgs/String``, given and received as ``str``), ``empty`` (``std_msgs/Empty``, None),
    ``image`` (``sensor_msgs/Image``) and ``compressed`` (``sensor_msgs/CompressedImage``), both
    given as BGR arrays and received as their messages. ``~name`` is a private topic of the node."""

    #: the command, as the user types it (error lines: "hrcopt-ros2: error: ...")
    program: str

    def param(self, name: str, default: Any) -> Any:
        """The node's parameter ``name`` (:data:`PARAMETERS`), ``default`` when not set."""

    def param_names(self) -> list[str]:
        """The parameters the user set."""

    def param_syntax(self, name: str, value: str) -> str:
        """How the user sets a parameter (``_session:=S``, ``-p session:=S``)."""

    def publisher(self, topic: str, kind: str, latched: bool = False) -> Publisher:
        """A publisher of ``kind`` on ``topic``; a late subscriber to a latched topic gets its
        last messages."""

    def subscribe(self, topic: str, kind: str, callback: Callable[[Any], None], latched: bool = False) -> Subscription:
        """Call ``callback`` with every message on ``topic`` (a latched topic's earlier ones too)."""

    def resolve(self, topic: str) -> str:
        """The topic's full name (``~human`` is ``/hrcopt/human``)."""

    def is_shutdown(self) -> bool: ...

    def log(self, level: str, text: str) -> None:
        """``info`` or ``warn``."""

    def close(self) -> None:
        """Leave the graph."""


class Publisher:
    """What :meth:`Transport.publisher` gives: called with a value, it publishes it;
    ``subscribers()`` is how many subscribers it reaches now."""

    def __init__(self, send: Callable[[Any], None], subscribers: Callable[[], int]) -> None:
        self.send, self.subscribers = send, subscribers

    def __call__(self, value: Any = None) -> None:
        self.send(value)


class Subscription:
    """What :meth:`Transport.subscribe` gives: ``publishers()`` is how many publishers it is
    connected to now (a message sent before its publisher is connected does not reach it);
    ``close()`` ends it."""

    def __init__(self, close: Callable[[], None], publishers: Callable[[], int]) -> None:
        self.close, self.publishers = close, publishers


def image_from_msg(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/Image`` (bgr8, rgb8, bgra8, rgba8, mono8) as a BGR or grey uint8 array."""
    channels = ENCODINGS.get(msg.encoding)
    if channels is None:
        raise HrcoptError(f"image encoding {msg.encoding!r} is not supported; expected one of {', '.join(ENCODINGS)}")
    if msg.height == 0 or msg.width == 0 or msg.step < msg.width * channels or len(msg.data) < msg.step * msg.height:
        raise HrcoptError(f"a {msg.width} x {msg.height} {msg.encoding} image needs step >= {msg.width * channels} and "
                          f"{msg.step * msg.height} bytes, got step {msg.step} and {len(msg.data)} bytes")
    rows = np.frombuffer(bytes(msg.data), np.uint8)[: msg.step * msg.height].reshape(msg.height, msg.step)
    image = rows[:, : msg.width * channels].reshape(msg.height, msg.width, channels)
    if msg.encoding == "mono8":
        return image[:, :, 0].copy()
    if msg.encoding.startswith("rgb"):
        image = image[:, :, 2::-1]
    return np.ascontiguousarray(image[:, :, :3])


def fill_image_msg(msg: Any, image: np.ndarray, frame_id: str = "camera") -> Any:
    """``msg`` (an empty ``sensor_msgs/Image``) holding a BGR uint8 array (bgr8)."""
    msg.header.frame_id = frame_id
    msg.height, msg.width = image.shape[:2]
    msg.encoding, msg.is_bigendian, msg.step = "bgr8", 0, image.shape[1] * 3
    msg.data = np.ascontiguousarray(image, np.uint8).tobytes()
    return msg


def image_from_compressed(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (jpeg or png, image_transport's ``format``) as a BGR array."""
    import cv2

    image = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise HrcoptError(f"a compressed image of format {msg.format!r} and {len(msg.data)} bytes could not be decoded; "
                          "expected a JPEG or PNG image")
    return image


def fill_compressed_msg(msg: Any, image: np.ndarray, frame_id: str = "camera") -> Any:
    """``msg`` (an empty ``sensor_msgs/CompressedImage``) holding a BGR array as JPEG."""
    import cv2

    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    if not ok:
        raise HrcoptError(f"a {image.shape} image could not be encoded as JPEG")
    msg.header.frame_id, msg.format, msg.data = frame_id, "bgr8; jpeg compressed bgr8", data.tobytes()
    return msg


def make_message(message_type: Any, kind: str, value: Any) -> Any:
    """A message of ``kind`` (:class:`Transport`) of ROS 1's or ROS 2's ``message_type`` holding ``value``."""
    if kind == "string":
        return message_type(data=value)
    if kind == "image":
        return fill_image_msg(message_type(), value)
    if kind == "compressed":
        return fill_compressed_msg(message_type(), value)
    return message_type()


def received(kind: str, msg: Any) -> Any:
    """What a subscriber to a topic of ``kind`` is given: a string's text, an image's message."""
    return msg.data if kind == "string" else msg


class TopicCamera:
    """The images of a camera topic: a capture is the first frame that arrives after it is
    asked for (never one from before the human's move)."""

    def __init__(self, transport: Transport, topic: str, image_transport: str = "raw", timeout_s: float = FRAME_TIMEOUT_S) -> None:
        self.transport = transport
        if image_transport not in IMAGE_TRANSPORTS:
            raise HrcoptError(f"image_transport must be one of {', '.join(IMAGE_TRANSPORTS)}, got {image_transport!r}")
        self.compressed = image_transport == "compressed"
        self.topic = f"{topic.rstrip('/')}/compressed" if self.compressed else topic
        self.timeout_s = timeout_s
        self._condition = threading.Condition()
        self._frame: Any = None
        self._count = 0
        self._subscription = transport.subscribe(self.topic, "compressed" if self.compressed else "image", self._on_image)

    def _on_image(self, msg: Any) -> None:
        with self._condition:
            self._count += 1
            self._frame = msg
            self._condition.notify_all()

    def capture(self) -> np.ndarray:
        from hrcopt.robot.camera import CameraError

        with self._condition:
            wanted = self._count + 1
            if not wait_unless_shut_down(self.transport, self._condition, lambda: self._count >= wanted, self.timeout_s):
                connected = self._subscription.publishers()
                raise CameraError(f"no image on {self.topic} within {self.timeout_s:g} s (from {connected} connected publisher"
                                  f"{'' if connected == 1 else 's'})")
            msg = self._frame
        return image_from_compressed(msg) if self.compressed else image_from_msg(msg)

    def close(self) -> None:
        self._subscription.close()


class TopicLines:
    """The JSON lines of a ``std_msgs/String`` topic (``~human``), one a message, for
    :class:`hrcopt.robot.sources.JsonSource`: a line is waited for up to the turn limit
    (``limit()``); a turn that passes without one is left to the clock (``{"timed_out": true}``).
    ``on_turn(started)`` is told when each wait starts (True) and ends (False)."""

    TIMED_OUT = '{"timed_out": true}'

    def __init__(self, transport: Transport, topic: str, limit: Callable[[], float],
                 on_turn: Callable[[bool], None] = lambda started: None) -> None:
        self.transport, self.limit, self.on_turn = transport, limit, on_turn
        self._condition = threading.Condition()
        self._queue: list[str] = []
        self._subscription = transport.subscribe(topic, "string", self._on_line)

    def _on_line(self, text: str) -> None:
        with self._condition:
            self._queue.append(text)
            self._condition.notify_all()

    def __iter__(self) -> TopicLines:
        return self

    def __next__(self) -> str:
        """The next line; the whole turn limit without one: a turn left to the clock. The node
        shutting down meanwhile raises :class:`NodeShutDown` (a turn cut short is not one left
        to the clock)."""
        self.on_turn(True)
        with self._condition:
            wait_unless_shut_down(self.transport, self._condition, lambda: bool(self._queue), float(self.limit()))
            line = self._queue.pop(0) if self._queue else self.TIMED_OUT
        self.on_turn(False)
        return line

    def close(self) -> None:
        self._subscription.close()


class TopicRobot:
    """A robot whose speech and pointing are messages: ``~say`` and ``~decision`` (the Nao's
    own driver, or any robot, carries them out)."""

    def __init__(self, say: Callable[[str], None], decision: Callable[[str], None]) -> None:
        self._say, self._decision = say, decision

    def say(self, text: str) -> None:
        self._say(text)

    def act(self, decision: Any) -> None:
        self._decision(json.dumps(decision.as_dict(), allow_nan=False))
        self.say(decision.says)

    def close(self) -> None:
        pass


def _float_list(value: Any, name: str) -> list[float]:
    if isinstance(value, str):
        value = [v for v in value.replace("[", "").replace("]", "").split(",") if v.strip()]
    try:
        return [float(v) for v in value]
    except (TypeError, ValueError):
        raise HrcoptError(f"{name} must be three numbers of seconds (g, w, b or g, w, c), got {value!r}") from None


def run_node(transport: Transport) -> int:
    """One session of the node over ``transport`` (the module's doc): 0 when it is complete, 2
    (``~status`` ``error: ...``, one line on stderr) when it cannot start or go on."""
    import sys

    from hrcopt.errors import UnknownNameError
    from hrcopt.robot.board import BoardLayout
    from hrcopt.robot.loop import RobotLoop
    from hrcopt.robot.perception import CameraCalibration, Perceiver
    from hrcopt.robot.recording import SessionRecorder
    from hrcopt.robot.sources import BoardCamera, JsonSource
    from hrcopt.scenario import load_scenario
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore, load_puzzles
    from hrcopt.study.plays import PuzzlePlay, TaskSetting
    from hrcopt.study.session import given_seconds
    from hrcopt.tasks import task_names
    from hrcopt.tasks.assembly import STUDY_SET

    status = transport.publisher("~status", "string", latched=True)
    session: str | None = None
    try:
        unknown = [name for name in transport.param_names() if name not in PARAMETERS]
        if unknown:
            raise HrcoptError(f"unknown parameter {unknown[0]!r}; expected one of {', '.join(PARAMETERS)}")

        def get(name: str) -> Any:
            return transport.param(name, PARAMETERS[name][0])

        def seconds(name: str) -> float:
            return cast(float, given_seconds(get(name), name))  # every such parameter has a default

        puzzles = load_puzzles(get("puzzles") or None)
        task = str(get("task"))
        if task not in task_names():
            raise UnknownNameError(f"unknown task {task!r}; expected one of {', '.join(task_names())}")
        scenario = get("scenario") or None
        if task != "assembly" and scenario is None:
            raise HrcoptError(f"task {task!r} has no printed board to perceive; the robot's camera sees the assembly task's puzzles "
                              "(a scenario's task: the parameter scenario, the human's actions on ~human)")
        turn_limit = seconds("turn_limit")
        settle_s, min_frames = settle_parameters(get("settle"), get("min_frames"))
        study = Study(StudyStore(str(get("db"))), puzzles)
        session = get("session") or None
        setting: TaskSetting | RobotSetting
        if session is None and scenario is not None:
            loaded = load_scenario(scenario)
            if not loaded.multi_turn:
                raise HrcoptError(f"scenario {scenario}: the robot loop plays a task over iterations: expected a [task] table")
            setting = TaskSetting(loaded.name, str(get("metric_set") or loaded.metrics))
            session = study.create_participant(StudySettings(setting, turn_limit, 0.0), sessions=1)["sessions"][0]["id"]
        elif session is None:
            i1, i2 = get("i1"), get("i2")
            setting = RobotSetting.build(str(get("metric_set") or STUDY_SET), _float_list(get("human_times"), "human_times"),
                                         _float_list(get("robot_times"), "robot_times"), None if i1 is None else float(i1),
                                         None if i2 is None else float(i2))
            session = study.create_participant(StudySettings(setting, turn_limit, 0.0), [str(get("puzzle"))])["sessions"][0]["id"]
        elif scenario is not None:
            load_scenario(scenario)  # the task of the session to resume
        row = study.session_row(session)
        decisions = transport.publisher("~decision", "string", latched=True)
        say = transport.publisher("~say", "string")
        turns = transport.publisher("~turns", "string", latched=True)

        def turn_status(started: bool) -> None:
            status(f"{'human' if started else 'robot'}_turn {len(study.store.turns(session)) + 1}")

        def log(decision: Any) -> None:
            turn = study.store.turns(session)[-1]
            turns(json.dumps(dict(turn), default=str, allow_nan=False))

        play = study.play_of(row)
        if isinstance(play, PuzzlePlay):
            layout = BoardLayout.from_puzzle(play.puzzle)
            calibration = get("calibration") or None
            perceiver = Perceiver(layout, None if calibration is None else CameraCalibration.load(calibration))
            camera = TopicCamera(transport, str(get("image_topic")), str(get("image_transport")))
            turn_ends, ending = [0], threading.Condition()

            def on_turn_end(_msg: Any) -> None:
                with ending:
                    turn_ends[0] += 1
                    ending.notify_all()

            transport.subscribe("~turn_end", "empty", on_turn_end)

            def wait_for_turn_end(limit: float) -> bool:
                with ending:
                    seen = turn_ends[0]
                    turn_status(True)
                    got = wait_unless_shut_down(transport, ending, lambda: turn_ends[0] > seen, limit)
                turn_status(False)
                return got

            transport.log("info", f"hrcopt: session {session}, puzzle {layout.puzzle.id}, case {row['case_name']}")
            source: Any = BoardCamera(camera, perceiver, wait_for_turn_end,
                                      instruction_wait_s=seconds("instruction_wait"),
                                      recapture_s=seconds("recapture"), settle_s=settle_s, min_frames=min_frames)
        else:
            def refused(text: str) -> None:
                transport.log("warn", f"hrcopt: {text}")
                status(f"refused: {text}")

            human = transport.resolve("~human")
            lines = TopicLines(transport, "~human", lambda: study.session_row(session)["turn_limit_s"], turn_status)
            transport.log("info", f"hrcopt: session {session}, task {play.name}, metric set {row['case_name']}")
            source = JsonSource(lines, human, refused, resume=transport.param_syntax("session", session))
        try:
            record = get("record") or None
            RobotLoop(study, session, source, TopicRobot(say, decisions),
                      recorder=None if record is None else SessionRecorder(record)).run(on_decision=log)
        finally:
            source.close()
        status("complete")
        transport.log("info", f"hrcopt: session {session} complete, task time {study.state(session)['task_time_s']:g} s")
        time.sleep(0.5)  # let the latched messages reach late subscribers
        return 0
    except (NodeShutDown, KeyboardInterrupt):  # rclpy's Ctrl-C also interrupts the loop's thread
        print(f"{transport.program}: the node was shut down; session {session} stays open "
              f"(resume it: {transport.param_syntax('session', str(session))})", file=sys.stderr)
        return SHUT_DOWN_STATUS
    except HrcoptError as exc:
        if not transport.is_shutdown():
            status(f"error: {exc}")
        print(f"{transport.program}: error: {exc}", file=sys.stderr)
        time.sleep(0.5)
        return 2

"""``hrcopt-ros``: the robot's side of the real experiment as a ROS 1 node (Fig. S1: "Implementation
of the conducted experiments using ROS").

On the puzzle, the node subscribes to a ``sensor_msgs/Image`` camera topic; when the human's turn
ends (a ``std_msgs/Empty`` on ``~turn_end``, or the study's 20 s turn limit) it perceives the
board, identifies the human's action, decides with the case's metric set (d_{M,S}, Eq. 6 and 12,
through the study's own turn, so that every turn is recorded in the study database). A scenario's
task (``~scenario``: a file with a ``[task]`` table) has no board to perceive: the human's action
comes as one JSON line a message on ``~human`` (``std_msgs/String``, the lines of
:class:`hrcopt.robot.sources.JsonSource`: ``{"action": "fasten"}``, ``{"state": {...}}``); no line
within the turn limit is a turn left to the clock, and a line it cannot use is refused
(``~status``) and not recorded. Either way the node publishes:

* ``~decision`` (``std_msgs/String``, JSON): the robot's action, the cube and slot to point at
  and where they are on the board (mm), the sentence to say, the accounted times;
* ``~say`` (``std_msgs/String``): every sentence the robot says (speech node, Nao's TTS...);
* ``~turns`` (``std_msgs/String``, JSON): the log of every recorded turn, as stored;
* ``~status`` (``std_msgs/String``): ``human_turn K``, ``robot_turn K``, ``complete``, ``refused: ...``
  (a line on ``~human`` not recorded), ``error: ...``.

Parameters (private, from the parameter server or ``_name:=value``): ``~scenario`` (a scenario
file: play its task; ``~metric_set`` then defaults to the file's), ``~puzzle`` (puzzle-2),
``~puzzles`` (a directory of extra puzzle files), ``~metric_set`` (C1, C2, C3), ``~human_times``
and ``~robot_times`` (g,w,b and g,w,c in s, the paper's [20, 0, 20] and [60, 20, 60]), ``~i1``,
``~i2`` (the human model, C3), ``~turn_limit`` (20 s), ``~db`` (the study database),
``~session`` (resume it), ``~image_topic`` (``camera/image_raw``), ``~calibration`` (a camera
calibration file), ``~instruction_wait`` (s before the robot looks whether its instruction is
carried out).

Debian's ROS packages (``ros-core``, ``python3-rospy``, ``python3-sensor-msgs``,
``python3-std-msgs``) install into the system Python's ``/usr/lib/python3/dist-packages``.
:func:`import_rospy` lets the project's Python (the same minor version, 3.11 on bookworm) reach
them: when ``import rospy`` fails it appends that directory (or ``HRCOPT_ROS_PYTHONPATH``) to the
*end* of ``sys.path``, so that the project's own packages (numpy...) still come first.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time

import numpy as np

from hrcopt.errors import HrcoptError

DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"
#: how long a capture waits for a frame newer than the request
FRAME_TIMEOUT_S = 30.0


class RosUnavailableError(HrcoptError):
    """rospy (ROS 1) cannot be imported."""


def import_rospy():
    """rospy, from this Python's path or from Debian's ROS packages (see the module's doc)."""
    try:
        import rospy
    except ImportError:
        extra = os.environ.get("HRCOPT_ROS_PYTHONPATH", DEBIAN_DIST_PACKAGES)
        for path in extra.split(os.pathsep):
            if path and path not in sys.path:
                sys.path.append(path)
        try:
            import rospy
        except ImportError as exc:
            raise RosUnavailableError(
                f"rospy (ROS 1) is not importable ({exc}); on Debian: apt-get install ros-core python3-rospy python3-sensor-msgs "
                f"python3-std-msgs (into {DEBIAN_DIST_PACKAGES}, read by Python {sys.version_info[0]}.{sys.version_info[1]} "
                "only if it is the system's minor version), or set HRCOPT_ROS_PYTHONPATH") from None
    return rospy


ENCODINGS = {"bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4, "mono8": 1}


def image_from_msg(msg) -> np.ndarray:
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


def image_to_msg(image: np.ndarray, stamp=None, frame_id: str = "camera"):
    """A BGR uint8 array as a ``sensor_msgs/Image`` (bgr8)."""
    import_rospy()
    from sensor_msgs.msg import Image

    msg = Image()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = image.shape[:2]
    msg.encoding, msg.is_bigendian, msg.step = "bgr8", 0, image.shape[1] * 3
    msg.data = np.ascontiguousarray(image, np.uint8).tobytes()
    return msg


class RosCamera:
    """The images of a ROS topic (``--camera ros:TOPIC``): a capture is the first frame that
    arrives after it is asked for (never one from before the human's move)."""

    def __init__(self, topic: str, timeout_s: float = FRAME_TIMEOUT_S, init_node: bool = True) -> None:
        rospy = import_rospy()
        from sensor_msgs.msg import Image

        if init_node and not rospy.core.is_initialized():
            rospy.init_node("hrcopt_camera", anonymous=True, disable_signals=True)
        self.topic, self.timeout_s = topic, timeout_s
        self._condition = threading.Condition()
        self._frame: tuple[int, object] | None = None
        self._count = 0
        self._subscriber = rospy.Subscriber(topic, Image, self._on_image, queue_size=1, buff_size=2 ** 24)

    def _on_image(self, msg) -> None:
        with self._condition:
            self._count += 1
            self._frame = (self._count, msg)
            self._condition.notify_all()

    def capture(self) -> np.ndarray:
        from hrcopt.robot.camera import CameraError

        with self._condition:
            wanted = self._count + 1
            if not self._condition.wait_for(lambda: self._count >= wanted, self.timeout_s):
                raise CameraError(f"no image on {self.topic} within {self.timeout_s:g} s")
            _, msg = self._frame  # type: ignore[misc]
        return image_from_msg(msg)

    def close(self) -> None:
        self._subscriber.unregister()


class TopicLines:
    """The JSON lines of a ``std_msgs/String`` topic (``~human``), one a message, for
    :class:`hrcopt.robot.sources.JsonSource`: a line is waited for up to the turn limit
    (``limit()``); a turn that passes without one is left to the clock (``{"timed_out": true}``).
    ``on_turn(started)`` is told when each wait starts (True) and ends (False). The lines end
    when ROS shuts down."""

    TIMED_OUT = '{"timed_out": true}'

    def __init__(self, topic: str, limit, on_turn=lambda started: None) -> None:
        rospy = import_rospy()
        from std_msgs.msg import String

        self.rospy, self.limit, self.on_turn = rospy, limit, on_turn
        self._condition = threading.Condition()
        self._queue: list[str] = []
        self._subscriber = rospy.Subscriber(topic, String, self._on_line, queue_size=10)

    def _on_line(self, msg) -> None:
        with self._condition:
            self._queue.append(msg.data)
            self._condition.notify_all()

    def __iter__(self):
        return self

    def __next__(self) -> str:
        """The next line; the whole turn limit without one: a turn left to the clock. ROS shutting
        down ends the lines (a turn cut short is not one left to the clock)."""
        if self.rospy.is_shutdown():
            raise StopIteration
        self.on_turn(True)
        deadline = time.monotonic() + float(self.limit())
        with self._condition:
            while not self._queue and time.monotonic() < deadline:
                if self.rospy.is_shutdown():
                    raise StopIteration
                self._condition.wait(min(deadline - time.monotonic(), 0.2))
            line = self._queue.pop(0) if self._queue else self.TIMED_OUT
        self.on_turn(False)
        return line

    def close(self) -> None:
        self._subscriber.unregister()


class RosRobot:
    """A robot whose speech and pointing are ROS messages: ``~say`` and ``~decision`` (the
    Nao's own driver, or any robot, carries them out)."""

    def __init__(self, say_publisher, decision_publisher) -> None:
        self.say_publisher, self.decision_publisher = say_publisher, decision_publisher

    def say(self, text: str) -> None:
        from std_msgs.msg import String

        self.say_publisher.publish(String(data=text))

    def act(self, decision) -> None:
        from std_msgs.msg import String

        self.decision_publisher.publish(String(data=json.dumps(decision.as_dict(), allow_nan=False)))
        self.say(decision.says)

    def close(self) -> None:
        pass


def _float_list(value, name: str) -> list[float]:
    if isinstance(value, str):
        value = [v for v in value.replace("[", "").replace("]", "").split(",") if v.strip()]
    try:
        return [float(v) for v in value]
    except (TypeError, ValueError):
        raise HrcoptError(f"~{name} must be three numbers of seconds (g, w, b or g, w, c), got {value!r}") from None


def main(argv: list[str] | None = None) -> int:
    """The ``hrcopt-ros`` entry point: run one session with the node's parameters."""
    rospy = import_rospy()
    from std_msgs.msg import Empty, String

    from hrcopt.robot.board import BoardLayout
    from hrcopt.robot.loop import RobotLoop
    from hrcopt.robot.perception import CameraCalibration, Perceiver
    from hrcopt.robot.sources import BoardCamera, JsonSource
    from hrcopt.errors import UnknownNameError
    from hrcopt.scenario import load_scenario
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore, load_puzzles
    from hrcopt.study.plays import PuzzlePlay, TaskSetting
    from hrcopt.tasks import task_names
    from hrcopt.tasks.assembly import STUDY_SET

    rospy.init_node("hrcopt", argv=argv if argv is not None else sys.argv, disable_signals=False)
    status = rospy.Publisher("~status", String, queue_size=10, latch=True)
    try:
        get = rospy.get_param
        puzzles = load_puzzles(get("~puzzles", "") or None)
        task = str(get("~task", "assembly"))
        if task not in task_names():
            raise UnknownNameError(f"unknown ~task {task!r}; expected one of {', '.join(task_names())}")
        scenario = get("~scenario", "") or None
        if task != "assembly" and scenario is None:
            raise HrcoptError(f"~task {task!r} has no printed board to perceive; the robot's camera sees the assembly task's puzzles "
                              "(a scenario's task: ~scenario FILE, the human's actions on ~human)")
        turn_limit = float(get("~turn_limit", 20.0))
        study = Study(StudyStore(str(get("~db", "study.sqlite"))), puzzles)
        session = get("~session", "") or None
        if session is None and scenario is not None:
            loaded = load_scenario(scenario)
            if not loaded.multi_turn:
                raise HrcoptError(f"~scenario {scenario}: the robot loop plays a task over iterations: expected a [task] table")
            setting = TaskSetting(loaded.name, str(get("~metric_set", "") or loaded.metrics))
            session = study.create_participant(StudySettings(setting, turn_limit, 0.0), sessions=1)["sessions"][0]["id"]
        elif session is None:
            i1, i2 = get("~i1", None), get("~i2", None)
            setting = RobotSetting.build(str(get("~metric_set", STUDY_SET)),
                                         _float_list(get("~human_times", [20.0, 0.0, 20.0]), "human_times"),
                                         _float_list(get("~robot_times", [60.0, 20.0, 60.0]), "robot_times"),
                                         None if i1 is None else float(i1), None if i2 is None else float(i2))
            puzzle = str(get("~puzzle", "puzzle-2"))
            session = study.create_participant(StudySettings(setting, turn_limit, 0.0), [puzzle])["sessions"][0]["id"]
        elif scenario is not None:
            load_scenario(scenario)  # the task of the session to resume
        row = study.session_row(session)
        decisions = rospy.Publisher("~decision", String, queue_size=10, latch=True)
        say = rospy.Publisher("~say", String, queue_size=10)
        turns = rospy.Publisher("~turns", String, queue_size=10, latch=True)

        def turn_status(started: bool) -> None:
            status.publish(String(data=f"{'human' if started else 'robot'}_turn {len(study.store.turns(session)) + 1}"))

        def log(decision) -> None:
            turn = study.store.turns(session)[-1]
            turns.publish(String(data=json.dumps(dict(turn), default=str, allow_nan=False)))

        play = study.play_of(row)
        if isinstance(play, PuzzlePlay):
            layout = BoardLayout.from_puzzle(play.puzzle)
            calibration = get("~calibration", "") or None
            perceiver = Perceiver(layout, None if calibration is None else CameraCalibration.load(calibration))
            camera = RosCamera(str(get("~image_topic", "camera/image_raw")), init_node=False)
            ended = threading.Event()
            rospy.Subscriber("~turn_end", Empty, lambda _msg: ended.set(), queue_size=1)

            def wait_for_turn_end(limit: float) -> bool:
                ended.clear()
                turn_status(True)
                got = ended.wait(limit)
                turn_status(False)
                return got

            rospy.loginfo("hrcopt: session %s, puzzle %s, case %s", session, layout.puzzle.id, row["case_name"])
            source = BoardCamera(camera, perceiver, wait_for_turn_end, instruction_wait_s=float(get("~instruction_wait", 1.0)),
                                 recapture_s=0.2)
        else:
            def refused(text: str) -> None:
                rospy.logwarn("hrcopt: %s", text)
                status.publish(String(data=f"refused: {text}"))

            lines = TopicLines(rospy.resolve_name("~human"), lambda: study.session_row(session)["turn_limit_s"], turn_status)
            rospy.loginfo("hrcopt: session %s, task %s, metric set %s", session, play.name, row["case_name"])
            source = JsonSource(lines, rospy.resolve_name("~human"), refused, resume=f"_session:={session}")
        try:
            RobotLoop(study, session, source, RosRobot(say, decisions)).run(on_decision=log)
        finally:
            source.close()
        status.publish(String(data="complete"))
        rospy.loginfo("hrcopt: session %s complete, task time %g s", session, study.state(session)["task_time_s"])
        time.sleep(0.5)  # let the latched messages reach late subscribers
        return 0
    except HrcoptError as exc:
        status.publish(String(data=f"error: {exc}"))
        print(f"hrcopt-ros: error: {exc}", file=sys.stderr)
        time.sleep(0.5)
        return 2


if __name__ == "__main__":
    sys.exit(main())

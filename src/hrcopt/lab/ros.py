"""The simulated lab on a ROS graph (``hrcopt lab ros``): the scene stands in for the lab around
the robot's node (``hrcopt-ros`` on ROS 1, ``hrcopt-ros2`` on ROS 2, :mod:`hrcopt.robot.node`),
so that a lab's launch files, topics and study database can be tried before a robot and a
participant are booked. The node runs unchanged; this process is its world:

* the camera: the scene's camera (:class:`hrcopt.lab.simulation.MujocoCamera`) rendered
  ``rate_hz`` times a second and published as ``sensor_msgs/Image`` (bgr8) on the node's
  camera topic;
* the participant: at each ``human_turn K`` of the node's ``~status`` they make their move in
  the scene (:class:`hrcopt.lab.participant.ScriptedParticipant`), the camera shows it, and
  their turn ends on ``~turn_end`` (``std_msgs/Empty``), as a lab's button or the study page
  ends it;
* the robot's body: each decision on the node's ``~decision`` is carried out in the scene by
  the simulated robot (:class:`hrcopt.lab.robot.SimRobot`: its arm sets the named cube down, takes
  the wrong one back, or passes), which the node then sees done through the camera.

It ends when the node's status is ``complete`` (exit 0) or ``error: ...`` (the node's error).
The scene is rendered in this process's main thread only (MuJoCo's GL context belongs to the
thread that made it); the transport's callbacks only queue what they receive."""

from __future__ import annotations

import json
import queue
import sys
import time
from typing import TextIO

from hrcopt.errors import HrcoptError
from hrcopt.lab.participant import ScriptedParticipant
from hrcopt.lab.robot import SimRobot
from hrcopt.lab.simulation import MujocoCamera
from hrcopt.robot.loop import Decision
from hrcopt.robot.node import NODE_NAME, Transport

#: the name of the simulated lab's node on the graph
LAB_NODE_NAME = "hrcopt_lab"
#: how long the lab waits for the robot's node to answer (a status, a decision) before it gives up
NODE_WAIT_S = 120.0


class LabOnRosError(HrcoptError):
    """The robot's node did not answer, or ended with an error."""


def ros_transport(version: int, name: str = LAB_NODE_NAME) -> Transport:
    """The transport of a node named ``name`` on ROS ``version`` (1: rospy, 2: rclpy)."""
    if version == 1:
        from hrcopt.robot.ros_node import Ros1

        return Ros1(name, argv=[name])
    if version == 2:
        from hrcopt.robot.ros2_node import Ros2

        return Ros2(name, args=[])
    raise HrcoptError(f"--ros must be 1 or 2, got {version!r}")


class LabOnRos:
    """The scene of ``view`` (its simulation) around the robot's node named ``node``, through
    ``transport``: frames on ``image_topic`` at ``rate_hz``, the ``participant``'s moves at the
    node's human turns (ended on ``~turn_end`` after ``show_s`` of frames showing the move), the
    node's decisions carried out by ``robot``. ``log`` is told what happens, one line each."""

    def __init__(self, transport: Transport, view: MujocoCamera, participant: ScriptedParticipant, robot: SimRobot, *,
                 image_topic: str = "/camera/image_raw", node: str = NODE_NAME, rate_hz: float = 5.0, show_s: float = 0.5,
                 turn_limit_s: float = 20.0, log: TextIO | None = None) -> None:
        if not rate_hz > 0:
            raise HrcoptError(f"--rate must be a positive number of frames a second, got {rate_hz!r}")
        self.transport, self.view, self.participant, self.robot = transport, view, participant, robot
        self.period_s, self.show_s, self.turn_limit_s = 1.0 / rate_hz, show_s, turn_limit_s
        self.log = log if log is not None else sys.stderr
        self.events: queue.Queue[tuple[str, str]] = queue.Queue()
        self.camera = transport.publisher(image_topic, "image")
        self.turn_end = transport.publisher(f"/{node}/turn_end", "empty")
        self.subscriptions = [transport.subscribe(f"/{node}/{kind}", "string", self._queue(kind), latched=True)
                              for kind in ("status", "decision")]
        self.decisions: list[dict] = []

    def _queue(self, kind: str):
        return lambda text: self.events.put((kind, text))

    def _say(self, line: str) -> None:
        print(f"lab: {line}", file=self.log, flush=True)

    def run(self, wait_s: float = NODE_WAIT_S) -> list[dict]:
        """Play the session to its end: the node's decisions, in order. :class:`LabOnRosError`
        when the node ends with an error or says nothing for ``wait_s``."""
        turns_played: set[int] = set()
        decided: set[int] = set()
        pending_turn_end = False
        shown_since = 0.0
        heard = time.monotonic()
        while True:
            if self.transport.is_shutdown():
                raise LabOnRosError("the simulated lab's node was shut down")
            frame_at = time.monotonic()
            self.camera(self.view.capture())
            if pending_turn_end and frame_at - shown_since >= self.show_s and self.turn_end.subscribers() > 0:
                self.turn_end()
                pending_turn_end = False
            try:
                while True:
                    kind, text = self.events.get_nowait()
                    heard = time.monotonic()
                    if kind == "status":
                        if text == "complete":
                            self._say("the node says the session is complete")
                            return self.decisions
                        if text.startswith("error"):
                            raise LabOnRosError(f"the robot's node ended with {text!r}")
                        if text.startswith("human_turn "):
                            turn = int(text.split()[1])
                            if turn not in turns_played:
                                turns_played.add(turn)
                                self.participant.end_turn(self.turn_limit_s)
                                self._say(f"turn {turn}: the participant plays {self.participant.actions[self.participant.played - 1]}")
                                pending_turn_end, shown_since = True, time.monotonic()
                    else:
                        message = json.loads(text)
                        if message["turn"] in decided:
                            continue
                        decided.add(message["turn"])
                        self.decisions.append(message)
                        self._say(f"turn {message['turn']}: the node decides {message['robot_action']}")
                        self.robot.act(Decision.from_dict(message))
            except queue.Empty:
                pass
            if time.monotonic() - heard > wait_s:
                raise LabOnRosError(f"the robot's node said nothing for {wait_s:.0f} s (is it running, on this graph?)")
            time.sleep(max(0.0, self.period_s - (time.monotonic() - frame_at)))

    def close(self) -> None:
        for subscription in self.subscriptions:
            subscription.close()
        self.robot.close()

"""``hrcopt-ros``: the robot's node (:mod:`hrcopt.robot.node`: its topics, parameters and
behaviour) on ROS 1 (Fig. S1: "Implementation of the conducted experiments using ROS"):
parameters private, from the parameter server or ``_name:=value``; latched topics are rospy's.

Debian's ROS packages (``ros-core``, ``python3-rospy``, ``python3-sensor-msgs``,
``python3-std-msgs``) install into the system Python's ``/usr/lib/python3/dist-packages``.
:func:`import_rospy` lets the project's Python (the same minor version, 3.11 on bookworm) reach
them: when ``import rospy`` fails it appends that directory (or ``HRCOPT_ROS_PYTHONPATH``) to the
*end* of ``sys.path``, so that the project's own packages (numpy...) still come first.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

from hrcopt.robot.node import (NODE_NAME, Publisher, RosUnavailableError, Subscription, TopicCamera, make_message, received,
                               run_node)

DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"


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
            if importlib.util.find_spec("rclpy") is not None:
                raise RosUnavailableError(
                    f"rospy (ROS 1) is not importable ({exc}): this environment has ROS 2 (the ros2 extra), whose message "
                    "packages (std_msgs, sensor_msgs, rosgraph_msgs) shadow Debian's ROS 1 ones; run hrcopt-ros from an "
                    "environment without it") from None
            raise RosUnavailableError(
                f"rospy (ROS 1) is not importable ({exc}); on Debian: apt-get install ros-core python3-rospy python3-sensor-msgs "
                f"python3-std-msgs (into {DEBIAN_DIST_PACKAGES}, read by Python {sys.version_info[0]}.{sys.version_info[1]} "
                "only if it is the system's minor version), or set HRCOPT_ROS_PYTHONPATH") from None
    return rospy


class Ros1:
    """The node's :class:`hrcopt.robot.node.Transport` on ROS 1 (rospy, initialised here).

    Ctrl-C (SIGINT) and SIGTERM shut rospy down in a thread of their own: rospy's own handler
    does it in the interrupted thread, and when that thread was inside a publish (rospy's queued
    connection holds its lock) closing the connection waits for that lock forever."""

    program = "hrcopt-ros"

    def __init__(self, name: str = NODE_NAME, argv: list[str] | None = None, anonymous: bool = False,
                 disable_signals: bool = False) -> None:
        self.rospy = rospy = import_rospy()
        from sensor_msgs.msg import CompressedImage, Image
        from std_msgs.msg import Empty, String

        self.types = {"string": String, "empty": Empty, "image": Image, "compressed": CompressedImage}
        if not rospy.core.is_initialized():
            rospy.init_node(name, argv=argv if argv is not None else sys.argv, anonymous=anonymous, disable_signals=True)
            if not disable_signals:
                for signum in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(signum, self._shut_down)

    def _shut_down(self, signum: int, _frame: Any) -> None:
        threading.Thread(target=self.rospy.signal_shutdown, args=(f"signal-{signum}",), name="hrcopt-ros-shutdown").start()

    def param(self, name: str, default: Any) -> Any:
        return self.rospy.get_param(f"~{name}", default)

    def param_names(self) -> list[str]:
        private = self.rospy.resolve_name("~").rstrip("/") + "/"
        return [n[len(private):] for n in self.rospy.get_param_names() if n.startswith(private)]

    def param_syntax(self, name: str, value: str) -> str:
        return f"_{name}:={value}"

    def publisher(self, topic: str, kind: str, latched: bool = False) -> Publisher:
        publisher = self.rospy.Publisher(topic, self.types[kind], queue_size=10, latch=latched)
        return Publisher(lambda value: publisher.publish(make_message(self.types[kind], kind, value)), publisher.get_num_connections)

    def subscribe(self, topic: str, kind: str, callback: Callable[[Any], None], latched: bool = False) -> Subscription:
        subscriber = self.rospy.Subscriber(topic, self.types[kind], lambda msg: callback(received(kind, msg)),
                                           queue_size=1 if kind in ("image", "compressed") else 50, buff_size=2 ** 24)

        def connected() -> int:
            # get_num_connections() counts a publisher before the handshake, while what it sends is lost; md5sum
            # comes with the publisher's header
            with subscriber.impl.c_lock:
                return sum(c.md5sum is not None for c in subscriber.impl.connections)

        return Subscription(subscriber.unregister, connected)

    def resolve(self, topic: str) -> str:
        return self.rospy.resolve_name(topic)

    def is_shutdown(self) -> bool:
        return self.rospy.is_shutdown()

    def log(self, level: str, text: str) -> None:
        (self.rospy.logwarn if level == "warn" else self.rospy.loginfo)(text)

    def close(self) -> None:
        """Shut rospy's node down (the process has one; it cannot start another)."""
        self.rospy.signal_shutdown("closed")


def ros_camera(topic: str, image_transport: str = "raw") -> TopicCamera:
    """The images of a ROS 1 topic (``--camera ros:TOPIC``), in a node of their own."""
    return TopicCamera(Ros1("hrcopt_camera", anonymous=True, disable_signals=True), topic, image_transport)


def main(argv: list[str] | None = None) -> int:
    """The ``hrcopt-ros`` entry point: run one session with the node's parameters."""
    return run_node(Ros1(argv=argv))


if __name__ == "__main__":
    sys.exit(main())

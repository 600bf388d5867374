"""``hrcopt-ros2``: the robot's node (:mod:`hrcopt.robot.node`: its topics, parameters and
behaviour, the same as ``hrcopt-ros``'s) on ROS 2 (Fig. S1: "Implementation of the conducted
experiments using ROS"), through rclpy (``pip install -e ".[ros2]"``: rclpy with Fast DDS from
the Python package index; a ROS 2 installation's own rclpy works as well).

The parameters are the node's (``--ros-args -p name:=value``, or a params file:
``--ros-args --params-file FILE``; :data:`PARAMS_FILE` is one with every default); the latched
topics (``~decision``, ``~turns``, ``~status``) are published with the transient-local
durability, so that a late subscriber asking for it gets their last messages; the camera is
subscribed for the newest frame with its publishers' reliability (:meth:`Ros2.camera_qos`).
Processes on one machine find each other with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

from hrcopt.errors import HrcoptError
from hrcopt.robot.node import NODE_NAME, Publisher, RosUnavailableError, Subscription, make_message, received, run_node

#: a params file of the node with every parameter at its default (``--ros-args --params-file``)
PARAMS_FILE = Path(str(resources.files("hrcopt") / "data" / "ros2" / "hrcopt.yaml"))
#: the parameters rclpy gives every node
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
#: how many messages of a latched topic a late subscriber gets
LATCHED_DEPTH = 50
#: how long the node looks for the camera's publishers before it subscribes to the camera
CAMERA_DISCOVERY_S = 5.0


def import_rclpy():
    """rclpy (ROS 2), or one clear error saying how to install it."""
    try:
        import rclpy
        import sensor_msgs.msg  # noqa: F401
        import std_msgs.msg  # noqa: F401
    except ImportError as exc:
        raise RosUnavailableError(f"rclpy (ROS 2) is not importable ({exc}); pip install -e \".[ros2]\" (rclpy, std_msgs, "
                                  "sensor_msgs and Fast DDS from the package index), or source a ROS 2 installation") from None
    return rclpy


class Ros2:
    """The node's :class:`hrcopt.robot.node.Transport` on ROS 2: an rclpy node whose callbacks
    an executor runs in a thread of its own (the turn loop runs in the caller's)."""

    program = "hrcopt-ros2"

    def __init__(self, name: str = NODE_NAME, args: list[str] | None = None) -> None:
        self.rclpy = rclpy = import_rclpy()
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import CompressedImage, Image
        from std_msgs.msg import Empty, String

        self.types = {"string": String, "empty": Empty, "image": Image, "compressed": CompressedImage}
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        self.node = Node(name, context=self.context, allow_undeclared_parameters=True,
                         automatically_declare_parameters_from_overrides=True)
        self.qos = {"latched": QoSProfile(depth=LATCHED_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                                          durability=DurabilityPolicy.TRANSIENT_LOCAL),
                    "message": QoSProfile(depth=LATCHED_DEPTH, reliability=ReliabilityPolicy.RELIABLE),
                    "image": QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
                    "best effort image": qos_profile_sensor_data}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self._spin, name="hrcopt-ros2-executor", daemon=True)
        self._spinner.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def _qos(self, kind: str, latched: bool) -> Any:
        return self.qos["image" if kind in ("image", "compressed") else "latched" if latched else "message"]

    def camera_qos(self, topic: str, wait_s: float) -> Any:
        """The QoS of a subscription to the camera ``topic``, the newest frame (depth 1): reliable
        when every publisher of it found (within ``wait_s``) offers reliable, as image_transport's
        publishers do by default (a raw 640 x 480 frame, 900 KiB, is 15 fragments with Fast DDS's
        defaults; a best-effort reader that loses one loses the frame, and on a loaded machine
        it loses most; a reliable one gets the fragment again); else best effort, the sensor-data
        profile, which a reliable subscription would not match."""
        name = self.resolve(topic)
        deadline = time.monotonic() + wait_s
        while not (found := self.node.get_publishers_info_by_topic(name)) and time.monotonic() < deadline:
            time.sleep(0.05)
        from rclpy.qos import ReliabilityPolicy

        reliable = bool(found) and all(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE for info in found)
        return self.qos["image" if reliable else "best effort image"]

    def param(self, name: str, default: Any) -> Any:
        if not self.node.has_parameter(name):
            return default
        value = self.node.get_parameter(name).value
        return default if value is None else value

    def param_names(self) -> list[str]:
        return [n for n in self.node.get_parameters_by_prefix("") if n not in RCLPY_PARAMETERS]

    def param_syntax(self, name: str, value: str) -> str:
        return f"--ros-args -p {name}:={value}"

    def publisher(self, topic: str, kind: str, latched: bool = False) -> Publisher:
        publisher = self.node.create_publisher(self.types[kind], _name(topic), self._qos(kind, latched))
        return Publisher(lambda value: publisher.publish(make_message(self.types[kind], kind, value)), publisher.get_subscription_count)

    def subscribe(self, topic: str, kind: str, callback: Callable[[Any], None], latched: bool = False) -> Subscription:
        if kind in ("image", "compressed"):
            qos = self.camera_qos(topic, CAMERA_DISCOVERY_S)
            self.log("info", f"hrcopt: camera {self.resolve(topic)}: {qos.reliability.name.lower().replace('_', ' ')}")
        else:
            qos = self._qos(kind, latched)
        subscription = self.node.create_subscription(self.types[kind], _name(topic), lambda msg: callback(received(kind, msg)), qos)
        return Subscription(lambda: self.node.destroy_subscription(subscription), subscription.get_publisher_count)

    def resolve(self, topic: str) -> str:
        return self.node.resolve_topic_name(_name(topic))

    def is_shutdown(self) -> bool:
        return not self.context.ok()

    def log(self, level: str, text: str) -> None:
        if level == "warn":  # rclpy's logger wants one severity per calling line
            self.node.get_logger().warning(text)
        else:
            self.node.get_logger().info(text)

    def close(self) -> None:
        """Stop the executor and the node; shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        self._spinner.join(timeout=5)


def _name(topic: str) -> str:
    """ROS 2's spelling of a private topic: ``~/name``."""
    return f"~/{topic[1:].lstrip('/')}" if topic.startswith("~") else topic


def main(argv: list[str] | None = None) -> int:
    """The ``hrcopt-ros2`` entry point: run one session with the node's parameters (only ROS
    arguments: ``--ros-args -p name:=value``, ``--params-file FILE``)."""
    args = sys.argv if argv is None else argv
    try:
        import_rclpy()
        from rclpy.utilities import remove_ros_args

        extra = remove_ros_args(args)[1:]
        if extra:
            raise HrcoptError(f"unexpected argument {extra[0]!r}: the node's settings are ROS 2 parameters, e.g. "
                              "--ros-args -p puzzle:=puzzle-2 -p metric_set:=C2, or --ros-args --params-file FILE")
        transport = Ros2(args=args)
    except HrcoptError as exc:
        print(f"hrcopt-ros2: error: {exc}", file=sys.stderr)
        return 2
    try:
        return run_node(transport)
    finally:
        transport.close()


if __name__ == "__main__":
    sys.exit(main())

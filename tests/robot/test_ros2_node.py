"""``hrcopt-ros2`` (the node of test_ros_node.py on ROS 2, rclpy with Fast DDS) end to end: the
same driver publishes rendered camera images of a whole puzzle with a human error and ends each
turn; every decision the node publishes is checked, and the turns land in the study database;
the patient node over image_transport's compressed stream; the handover task from lines on
~human. The node starts from the shipped params file, whose values are the node's defaults.
Everything runs in a network namespace of its own. Without rclpy the tests skip saying why,
except where HRCOPT_REQUIRE_ROS2=1 (CI), where they fail."""

from __future__ import annotations

import os
import random

import pytest

from hrcopt.robot.node import PARAMETERS

from .ros_driver import (PATIENT, ROOT, TASK_LINES, expect_patient_session, expect_puzzle_with_an_error, expect_recorded_session,
                         expect_shut_down_after_one_turn, expect_task_from_lines, ros_ready, run_driver, without_module)


@pytest.fixture
def ros2(monkeypatch):
    """ROS 2 is here (or the test skips, or fails where it is required); discovery of an
    in-process node stays on this machine, in a domain of its own."""
    reason = ros_ready(2)
    if reason is not None:
        if os.environ.get("HRCOPT_REQUIRE_ROS2") == "1":
            pytest.fail(f"HRCOPT_REQUIRE_ROS2=1 but ROS 2 cannot run here: {reason}")
        pytest.skip(reason)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.randrange(1, 101)))


def test_the_shipped_params_file_gives_every_parameter_its_default_and_p_overrides_it(ros2):
    from hrcopt.robot.ros2_node import PARAMS_FILE, Ros2

    transport = Ros2("hrcopt", args=["hrcopt-ros2", "--ros-args", "--params-file", str(PARAMS_FILE), "-p", "metric_set:=C1",
                                     "-p", "i1:=0.6"])
    try:
        given = {name: transport.param(name, default) for name, (default, _) in PARAMETERS.items()}
        assert given == {name: default for name, (default, _) in PARAMETERS.items()} | {"metric_set": "C1", "i1": 0.6}
        assert sorted(transport.param_names()) == sorted(set(PARAMETERS) - {"i2"})
        assert transport.resolve("~human") == "/hrcopt/human"
    finally:
        transport.close()


@pytest.mark.parametrize(("args", "message"), [
    (["--ros-args", "-p", "metric_sets:=C2"], "unknown parameter 'metric_sets'; expected one of scenario, task, puzzle"),
    (["--ros-args", "-p", "instruction_wait:=-1.0"], "instruction_wait must be in [0, 3600] s, got -1.0"),
    (["_puzzle:=puzzle-2"], "unexpected argument '_puzzle:=puzzle-2': the node's settings are ROS 2 parameters"),
])
def test_a_bad_argument_or_parameter_is_one_error_line_and_exit_2(ros2, tmp_path, capsys, args, message):
    from hrcopt.robot.ros2_node import main

    assert main(["hrcopt-ros2", *args, "-p", f"db:={tmp_path / 'study.sqlite'}"] if args[0] == "--ros-args" else
                ["hrcopt-ros2", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hrcopt-ros2: error: ") and message in err


def test_a_missing_rclpy_is_one_clear_error(monkeypatch):
    from hrcopt.robot import ros2_node

    without_module(monkeypatch, "rclpy")
    with pytest.raises(ros2_node.RosUnavailableError, match=r'pip install -e "\.\[ros2\]"'):
        ros2_node.import_rclpy()


def test_the_camera_is_subscribed_with_its_publishers_reliability(ros2, monkeypatch):
    """A reliable camera (image_transport's default) is subscribed reliably: a raw frame comes in
    fragments, and a lost one is sent again; a best-effort camera (the sensor-data profile), and
    one not found, best effort, which matches either; a camera without frames is one error saying
    how many publishers are connected."""
    from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Image

    from hrcopt.robot import ros2_node
    from hrcopt.robot.camera import CameraError
    from hrcopt.robot.node import TopicCamera

    transport = ros2_node.Ros2("hrcopt", args=[])
    try:
        transport.node.create_publisher(Image, "/reliable/image_raw", 1)  # rclpy's default: reliable
        transport.node.create_publisher(Image, "/best_effort/image_raw", qos_profile_sensor_data)
        assert transport.camera_qos("/reliable/image_raw", 1.0).reliability == ReliabilityPolicy.RELIABLE
        assert transport.camera_qos("/best_effort/image_raw", 1.0).reliability == ReliabilityPolicy.BEST_EFFORT
        assert transport.camera_qos("/nobody/image_raw", 0.2).reliability == ReliabilityPolicy.BEST_EFFORT
        monkeypatch.setattr(ros2_node, "CAMERA_DISCOVERY_S", 0.2)
        with pytest.raises(CameraError, match=r"^no image on /nobody/image_raw within 0.5 s \(from 0 connected publishers\)$"):
            TopicCamera(transport, "/nobody/image_raw", timeout_s=0.5).capture()
    finally:
        transport.close()


@pytest.mark.slow
def test_the_node_decides_every_turn_of_a_puzzle_with_an_error_it_corrects(ros2, tmp_path):
    db, record = str(tmp_path / "study.sqlite"), str(tmp_path / "session.mcap")
    out = run_driver(2, "puzzle", "--record", record, "puzzle-1", "C2", "bgbwg", db)
    expect_puzzle_with_an_error(out, db)
    expect_recorded_session(record, out)


@pytest.mark.slow
def test_the_node_asks_again_then_records_a_pass_and_waits_for_a_late_instruction_on_compressed_images(ros2, tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_patient_session(run_driver(2, *PATIENT, "--compressed", db), db)


@pytest.mark.slow
def test_the_node_plays_a_scenario_task_from_lines_on_human(ros2, tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_task_from_lines(run_driver(2, "task", str(ROOT / "docs" / "examples" / "handover.toml"), db, *TASK_LINES), db)


@pytest.mark.slow
def test_a_node_shut_down_mid_session_leaves_it_open_saying_how_to_resume(ros2, tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_shut_down_after_one_turn(run_driver(2, "puzzle", "--interrupt-after", "1", "puzzle-1", "C2", "bgbwg", db), db)


def test_a_recorded_session_is_read_by_ros_2s_own_message_types(ros2, tmp_path, capsys):
    """Every message of a ``robot run --record`` recording deserializes with rclpy (the CDR
    of ROS 2's own sensor_msgs, geometry_msgs and std_msgs types, as ``ros2 bag play`` sends
    them) to what the mcap reader decodes."""
    import importlib

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import deserialize_message

    from hrcopt.cli.main import run_app
    from hrcopt.robot.perception import MIN_FRAMES  # board render writes so many frames of each of the 5 views

    images, record = tmp_path / "session", tmp_path / "session.mcap"
    assert run_app(["board", "render", "puzzle-2", "--human-actions", "b,g,g", "--out", str(images)]) == 0
    assert run_app(["robot", "run", "--camera", f"images:{images}", "--db", str(tmp_path / "study.sqlite"), "--record",
                    str(record)]) == 0
    capsys.readouterr()
    seen = {}
    with record.open("rb") as stream:
        for schema, channel, message, decoded in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            package, _, name = schema.name.split("/")
            msg = deserialize_message(message.data, getattr(importlib.import_module(f"{package}.msg"), name))
            if name == "CompressedImage":
                assert (msg.format, bytes(msg.data), msg.header.frame_id) == (decoded.format, bytes(decoded.data), "camera")
                assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (decoded.header.stamp.sec, decoded.header.stamp.nanosec)
            elif name == "PointStamped":
                assert (msg.point.x, msg.point.y, msg.point.z) == (decoded.point.x, decoded.point.y, decoded.point.z)
            else:
                assert msg.data == decoded.data
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
    assert seen["/camera/image_raw/compressed"] == 5 * MIN_FRAMES and seen["/hrcopt/decision"] == 3 and seen["/hrcopt/point_at"] == 1

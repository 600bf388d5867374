"""``hrcopt-ros`` end to end against a real roscore (Fig. S1 on ROS 1): a driver
(tests/robot/ros_driver.py, the same as ROS 2's) publishes rendered camera images of a whole
puzzle (with a human error the robot corrects) and ends each turn; every decision the node
publishes is checked, and the turns land in the study database. The patient node (over
image_transport's compressed images): a board it cannot see is asked for, then a pass; an
instruction carried out late is waited for. Everything
runs in a network namespace of its own (only its loopback), so no ROS server is reachable from
outside; the tests skip, saying why, where roscore, rospy or that namespace is missing."""

from __future__ import annotations

import pytest

from .ros_driver import (PATIENT, ROOT, TASK_LINES, expect_patient_session, expect_puzzle_with_an_error, expect_recorded_session,
                         expect_shut_down_after_one_turn, expect_task_from_lines, ros_ready, run_driver, without_module)

needs_ros = pytest.mark.skipif(ros_ready(1) is not None, reason=str(ros_ready(1)))


@needs_ros
@pytest.mark.slow
def test_the_node_decides_every_turn_of_a_puzzle_with_an_error_it_corrects(tmp_path):
    db, record = str(tmp_path / "study.sqlite"), str(tmp_path / "session.mcap")
    out = run_driver(1, "puzzle", "--record", record, "puzzle-1", "C2", "bgbwg", db)
    expect_puzzle_with_an_error(out, db)
    expect_recorded_session(record, out)


@needs_ros
@pytest.mark.slow
def test_the_node_asks_again_then_records_a_pass_and_waits_for_a_late_instruction_on_compressed_images(tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_patient_session(run_driver(1, *PATIENT, "--compressed", db), db)


@needs_ros
@pytest.mark.slow
def test_the_node_plays_a_scenario_task_from_lines_on_human(tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_task_from_lines(run_driver(1, "task", str(ROOT / "docs" / "examples" / "handover.toml"), db, *TASK_LINES), db)


def test_a_missing_rospy_is_one_clear_error(monkeypatch):
    from hrcopt.robot import ros_node

    without_module(monkeypatch, "rospy")
    monkeypatch.setenv("HRCOPT_ROS_PYTHONPATH", "/nonexistent")
    with pytest.raises(ros_node.RosUnavailableError, match="apt-get install ros-core python3-rospy"):
        ros_node.import_rospy()


@needs_ros
@pytest.mark.slow
def test_a_node_shut_down_mid_session_leaves_it_open_saying_how_to_resume(tmp_path):
    db = str(tmp_path / "study.sqlite")
    expect_shut_down_after_one_turn(run_driver(1, "puzzle", "--interrupt-after", "1", "puzzle-1", "C2", "bgbwg", db), db)

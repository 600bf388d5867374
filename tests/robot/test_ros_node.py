"""``hrcopt-ros`` end to end against a real roscore (Fig. S1 on ROS): a driver publishes rendered
camera images of a whole puzzle (with a human error the robot corrects) and ends each turn; every
decision the node publishes is checked, and the turns land in the study database. Everything
runs in a network namespace of its own (only its loopback), so no ROS server is reachable from
outside; the test skips, saying why, where roscore, rospy or that namespace is missing."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrcopt.study import StudyStore

ROOT = Path(__file__).resolve().parents[2]


def _ros_ready() -> str | None:
    if shutil.which("roscore") is None:
        return "roscore is not installed (apt-get install ros-core python3-rospy python3-sensor-msgs python3-std-msgs)"
    try:
        from hrcopt.robot.ros_node import import_rospy

        import_rospy()
    except Exception as exc:  # noqa: BLE001
        return str(exc)
    if shutil.which("unshare") is None or subprocess.run(["unshare", "--net", "true"], capture_output=True).returncode != 0:
        return "cannot make a network namespace (unshare --net, as root) to keep roscore off the network"
    return None


needs_ros = pytest.mark.skipif(_ros_ready() is not None, reason=str(_ros_ready()))


def _drive(tmp_path, puzzle, case, actions):
    db = tmp_path / "study.sqlite"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), str(ROOT), os.environ.get("PYTHONPATH", "")]))
    command = (f"ip link set lo up && exec {sys.executable} -m tests.robot.ros_driver {puzzle} {case} {actions} {db}")
    result = subprocess.run(["unshare", "--net", "sh", "-c", command], capture_output=True, text=True, timeout=240, cwd=ROOT, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.splitlines()[-1]), db


@needs_ros
@pytest.mark.slow
def test_the_node_decides_every_turn_of_a_puzzle_with_an_error_it_corrects(tmp_path):
    """Puzzle one (3 cubes) under C2, the human: b, g, b, w, g. The node must answer c (the
    wrong cube, where it lies), w, c, g (the cube to place and its slot) and then the end."""
    out, db = _drive(tmp_path, "puzzle-1", "C2", "bgbwg")
    assert out["node_rc"] == 0, out["node_err"]
    decisions = [json.loads(d) for d in out["received"]["decision"]]
    assert [(d["human_action"], d["robot_action"]) for d in decisions] == [("b", "c"), ("g", "w"), ("b", "c"), ("w", "g"), ("g", None)]
    first = decisions[0]
    assert (first["human_cube"], first["human_slot"], first["robot_cube"], first["robot_slot"]) == ("red", "A", "red", "A")
    assert first["says"] == "Take the red cube off slot A." and first["point_at"][0]["what"] == "slot A"
    place = decisions[3]
    assert place["says"] == f"Put the {place['robot_cube']} cube in slot {place['robot_slot']}."
    assert [p["what"] for p in place["point_at"]] == [f"cube {place['robot_cube']}", f"slot {place['robot_slot']}"]
    assert [d["task_time_s"] for d in decisions] == [80, 120, 200, 260, 280]
    assert decisions[-1]["complete"] and out["received"]["status"][-1] == "complete"
    assert "Take the red cube off slot A." in out["received"]["say"]
    logged = [json.loads(t) for t in out["received"]["turns"]]
    assert [t["human_action"] for t in logged] == list("bgbwg")
    store = StudyStore(str(db))
    (session,) = store.query("SELECT * FROM sessions")
    assert session["status"] == "finished" and session["case_name"] == "C2"
    assert [t["robot_action"] for t in store.turns(session["id"])] == ["c", "w", "c", "g", None]


@needs_ros
@pytest.mark.slow
def test_the_node_plays_a_scenario_task_from_lines_on_human(tmp_path):
    """The shipped handover line on ROS: the worker's actions as JSON lines on ~human; a line
    that is not JSON is refused and not recorded, a turn without a line is left to the clock
    (the worker waits), and the cobot's answers are Eq. 13's (it yields to the faster worker,
    fixes a drop, fastens when the worker waits)."""
    db = tmp_path / "study.sqlite"
    lines = ['{"action": "fasten"}', "{fasten", '{"action": "drop"}', "-", '{"state": {"done": 3, "tool_ready": false, '
             '"misaligned": false}}']
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), str(ROOT), os.environ.get("PYTHONPATH", "")]))
    command = " ".join(["ip link set lo up && exec", sys.executable, "-m tests.robot.ros_driver task",
                        str(ROOT / "docs" / "examples" / "handover.toml"), str(db), *(shlex.quote(line) for line in lines)])
    result = subprocess.run(["unshare", "--net", "sh", "-c", command], capture_output=True, text=True, timeout=240, cwd=ROOT, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["node_rc"] == 0, out["node_err"]
    decisions = [json.loads(d) for d in out["received"]["decision"]]
    assert [(d["human_action"], d["robot_action"], d["timed_out"]) for d in decisions] == [
        ("fasten", "wait", False), ("drop", "fix", False), ("wait", "help", True), ("fasten", None, False)]
    assert [d["task_time_s"] for d in decisions] == [10, 35, 60, 70] and decisions[-1]["complete"]
    assert decisions[1]["says"] == "I realign the dropped part." and all(d["point_at"] == [] for d in decisions)
    refused = [s for s in out["received"]["status"] if s.startswith("refused")]
    assert refused == ["refused: /hrcopt/human line 2: expected a JSON object, got '{fasten' (Expecting property name enclosed in "
                       "double quotes); not recorded"]
    # ~say is not latched: its first sentence may go before the driver's subscription connects
    assert out["received"]["say"][-3:] == ["I realign the dropped part.", "I fasten the next part.", "The task is complete."]
    store = StudyStore(str(db))
    (session,) = store.query("SELECT * FROM sessions")
    assert (session["task"], session["case_name"], session["status"]) == ("handover", "fast", "finished")
    assert [t["human_action"] for t in store.turns(session["id"])] == ["fasten", "drop", "wait", "fasten"]


class Msg:
    """A sensor_msgs/Image's fields (the conversion needs no ROS)."""

    def __init__(self, width, height, encoding, step, data):
        self.width, self.height, self.encoding, self.step, self.data = width, height, encoding, step, data


def test_camera_images_of_every_encoding_become_bgr_rows_padding_dropped():
    from hrcopt.errors import HrcoptError
    from hrcopt.robot.ros_node import image_from_msg

    bgr = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    padded = np.zeros((2, 12), np.uint8)
    padded[:, :9] = bgr.reshape(2, 9)
    assert np.array_equal(image_from_msg(Msg(3, 2, "bgr8", 12, padded.tobytes())), bgr)
    assert np.array_equal(image_from_msg(Msg(3, 2, "rgb8", 9, bgr[:, :, ::-1].tobytes())), bgr)
    rgba = np.concatenate([bgr[:, :, ::-1], np.full((2, 3, 1), 255, np.uint8)], axis=2)
    assert np.array_equal(image_from_msg(Msg(3, 2, "rgba8", 12, rgba.tobytes())), bgr)
    assert image_from_msg(Msg(3, 2, "mono8", 3, bytes(6))).shape == (2, 3)
    with pytest.raises(HrcoptError, match="encoding '16UC1' is not supported"):
        image_from_msg(Msg(3, 2, "16UC1", 6, bytes(12)))
    with pytest.raises(HrcoptError, match="needs step >= 9 and 18 bytes, got step 9 and 10 bytes"):
        image_from_msg(Msg(3, 2, "bgr8", 9, bytes(10)))


def test_a_missing_rospy_is_one_clear_error(monkeypatch):
    import builtins

    from hrcopt.robot import ros_node

    real_import = builtins.__import__

    def no_rospy(name, *args, **kwargs):
        if name == "rospy":
            raise ImportError("No module named 'rospy'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rospy)
    monkeypatch.setenv("HRCOPT_ROS_PYTHONPATH", "/nonexistent")
    with pytest.raises(ros_node.RosUnavailableError, match="apt-get install ros-core python3-rospy"):
        ros_node.import_rospy()

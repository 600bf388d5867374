"""``hrcopt lab ros`` (:mod:`hrcopt.lab.ros`): the simulated lab stands in for the robot's
world around the unchanged robot node on a ROS graph. Table 3's session of puzzle two (the
participant b, g, g) through the node on ROS 2 (and ROS 1 where it is installed): the node
perceives the scene's frames, decides Table 3's answers (C1: c, g, 160 s; C2: c, w, 140 s),
the scene's robot carries them out, and the study database holds the session finished.
Everything runs in a network namespace of its own; without ROS the tests skip saying why,
except where HRCOPT_REQUIRE_ROS2=1 (CI's ROS 2 stage), where the ROS 2 one fails."""

from __future__ import annotations

import itertools
import json
import os

import pytest

from tests.robot.ros_driver import ros_ready, run_driver

#: Table 3, puzzle two, the human b, g, g: the robot's answers and the accounted task time
TABLE_3 = {"C1": (["c", "g"], [80.0, 160.0]), "C2": (["c", "w", None], [80.0, 120.0, 140.0])}


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 1])
@pytest.mark.parametrize("case", ["C1", "C2"])
def test_the_node_plays_table_3_in_the_scene(version, case, scene_of_puzzle_two, tmp_path):
    reason = ros_ready(version)
    if reason is not None:
        if version == 2 and os.environ.get("HRCOPT_REQUIRE_ROS2") == "1":
            pytest.fail(f"HRCOPT_REQUIRE_ROS2=1 but ROS 2 cannot run here: {reason}")
        pytest.skip(reason)
    db = str(tmp_path / "study.sqlite")
    out = run_driver(version, str(scene_of_puzzle_two), case, "b,g,g", db, module="tests.lab.ros_lab_driver")
    assert out["lab_rc"] == 0 and out["node_rc"] == 0, (out["lab_err"], out["node_err"])
    actions, times = TABLE_3[case]
    (session,) = out["sessions"]
    assert (session["case_name"], session["status"]) == (case, "finished")
    assert [t["human_action"] for t in out["turns"]] == ["b", "g", "g"][:len(actions)]
    assert [t["robot_action"] for t in out["turns"]] == actions
    assert list(itertools.accumulate(t["iteration_time_s"] for t in out["turns"])) == times
    assert out["lab_out"].endswith("the board: orange in A, blue in B\n")

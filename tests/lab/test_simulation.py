"""The scene running: a cube set down comes to rest upright on the table where it was let go,
the truth of the board follows the slots' tolerance, and a scene
that is not puzzle two's, a camera it does not have, a missing file each raise a clear error."""

from __future__ import annotations

import pytest

from hrcopt.errors import HrcoptError
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.camera import CameraError


def test_a_cube_set_down_rests_on_the_table_where_it_was_let_go(scene_of_puzzle_two, puzzles):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    assert sim.board().by_slot == {} and all(sim.position_mm(c)[1] < 0 for c in ("orange", "blue"))  # in front of the sheet
    sim.set_down("orange", 85.0, 70.0, 20.0)
    x, y, z = sim.position_mm("orange")
    assert (x, y) == pytest.approx((85.0, 70.0), abs=0.5) and z == pytest.approx(20.0, abs=0.2)  # half of the 40 mm cube
    sim.set_down("blue", 85.0 + 60.0 - 13.0, 70.0)  # 13 mm from slot B's centre: beyond its 12 mm tolerance
    assert sim.board().by_slot == {"A": "orange"}
    sim.set_down("blue", 145.0 - 11.0, 70.0)
    assert sim.board().by_slot == {"A": "orange", "B": "blue"}


def test_a_scene_of_another_puzzle_an_unknown_camera_and_a_missing_file_are_refused(scene_of_puzzle_two, puzzles, tmp_path):
    with pytest.raises(HrcoptError, match="is the scene of 'puzzle-2', the session's puzzle is 'puzzle-1'"):
        LabSimulation(scene_of_puzzle_two, puzzles["puzzle-1"])
    with pytest.raises(CameraError, match="has no camera 'side'; expected one of robot, overhead"):
        LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"]).camera("side")
    with pytest.raises(HrcoptError, match="no scene file"):
        LabSimulation(tmp_path / "scene.xml", puzzles["puzzle-2"])
    other = tmp_path / "other.xml"
    other.write_text("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    with pytest.raises(HrcoptError, match="not a scene of hrcopt"):
        LabSimulation(other, puzzles["puzzle-2"])

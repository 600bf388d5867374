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


def test_a_dropped_cube_lands_where_physics_takes_it_and_is_perceived_as_it_lies(scene_of_puzzle_two, puzzles):
    """The blue cube let go 20 mm over the table, 15 mm from slot B's centre, flying at 0.4 m/s
    towards the orange cube in slot A: it hits it, pushes it along, and bounces back; the
    perceiver finds each cube where physics left it (within 1.5 mm), the orange one still in A,
    the blue one between the slot's tolerance and its margin: unsure, as the board truly is."""
    from hrcopt.robot.perception import CameraCalibration, Perceiver

    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    sim.set_down("orange", 85.0, 70.0)
    orange = sim.position_mm("orange")
    sim.set_down("blue", 130.0, 70.0, drop_mm=20.0, velocity_mm_s=(-400.0, 0.0, 0.0))
    pushed, blue = sim.position_mm("orange"), sim.position_mm("blue")
    assert orange[0] - pushed[0] > 0.5  # pushed by the blue cube
    assert blue[0] > 130.0 and blue[2] == pytest.approx(20.0, abs=0.2)  # bounced back, upright on the table
    perceiver = Perceiver(sim.layout, CameraCalibration.load(scene_of_puzzle_two.parent / "robot.calibration.json"))
    state = perceiver.perceive(sim.camera().capture())
    for sighting in state.sightings:
        x, y, _ = sim.position_mm(sighting.cube)
        assert abs(sighting.x_mm - x) < 1.5 and abs(sighting.y_mm - y) < 1.5, sighting
    assert sim.board().by_slot == state.by_slot == {"A": "orange"} and not state.exact
    assert [what for what, _ in state.ambiguous] == ["cube blue"]

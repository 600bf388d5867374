"""The scene built from puzzle two's board file: the folder holds the MJCF, its textures and a
calibration file per camera; each calibration file is MuJoCo's camera (the board markers' corners
the camera renders lie where the calibration's pinhole projects them, within a pixel); from both
cameras the perceiver sees the board exact, and a cube set down at a known point where it is."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrcopt.files import MANIFEST
from hrcopt.lab.scene import IMAGE_SIZE, scene_cameras
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.board import BOARD_MARKER_IDS
from hrcopt.robot.perception import CameraCalibration, Perceiver


def test_the_scene_folder_holds_the_mjcf_its_textures_and_each_cameras_calibration(scene_of_puzzle_two):
    folder = scene_of_puzzle_two.parent
    assert scene_of_puzzle_two.name == "scene.xml"
    expected = {"scene.xml", "sheet.png", "orange.top.png", "orange.side.png", "blue.top.png", "blue.side.png",
                "robot.calibration.json", "overhead.calibration.json"}
    assert {p.name for p in folder.iterdir()} == expected | {MANIFEST}
    assert set(json.loads((folder / MANIFEST).read_text())["files"]) == expected
    robot = CameraCalibration.load(folder / "robot.calibration.json")
    assert robot.image_size == IMAGE_SIZE and robot.camera_matrix[0, 0] == robot.camera_matrix[1, 1] == 545.0


@pytest.mark.parametrize("camera", ["robot", "overhead"])
def test_each_calibration_file_is_the_mujoco_camera_and_the_perceiver_sees_the_board(scene_of_puzzle_two, puzzles, camera):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    calibration = CameraCalibration.load(scene_of_puzzle_two.parent / f"{camera}.calibration.json")
    perceiver = Perceiver(sim.layout, calibration)
    image = sim.camera(camera).capture()
    assert image.shape == (IMAGE_SIZE[1], IMAGE_SIZE[0], 3) and image.dtype == np.uint8
    pose = next(c.pose for c in scene_cameras(sim.layout) if c.name == camera)
    r, t = pose.rotation_translation()
    detected = dict(perceiver.detect(image))
    assert set(BOARD_MARKER_IDS) <= set(detected)
    for marker_id in BOARD_MARKER_IDS:
        corners = np.column_stack([sim.layout.board_marker_corners(marker_id), np.zeros(4)])
        projected = (corners @ r.T + t) @ calibration.camera_matrix.T
        projected = projected[:, :2] / projected[:, 2:]
        assert np.abs(detected[marker_id] - projected).max() < 1.0, (marker_id, detected[marker_id], projected)
    state = perceiver.perceive(image)
    assert state.exact and state.by_slot == {} and sorted(state.off_board) == ["blue", "orange"]
    sim.set_down("blue", 141.0, 73.0, 15.0)  # in slot B (145, 70), 5 mm from its centre
    state = perceiver.perceive(sim.camera(camera).capture())
    assert state.exact and state.by_slot == {"B": "blue"}
    blue = next(s for s in state.sightings if s.cube == "blue")
    assert abs(blue.x_mm - 141.0) < 1.5 and abs(blue.y_mm - 73.0) < 1.5

"""The synthetic camera: a rendered scene's truth lists what is out of view; the arm never hides a
cube's marker; the camera pose is a rotation looking at its target; noise changes the image,
not the state."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.robot.camera import CameraError
from hrcopt.robot.perception import Perceiver, PuzzleState
from hrcopt.robot.synthetic import CameraPose, CubePlacement, Noise

from .conftest import PUZZLES


def test_the_pose_is_a_rotation_and_the_target_projects_to_the_image_centre(cameras):
    camera = cameras["puzzle-2"]
    pose = CameraPose.looking_at((115, 70), 500, 35, 120, roll_deg=7)
    r, _ = pose.rotation_translation()
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert camera.project(pose, np.array([[115.0, 70.0, 0.0]]))[0] == pytest.approx([319.5, 239.5])
    with pytest.raises(CameraError, match="behind the camera"):
        camera.project(pose, np.array([[115.0, 70.0, 900.0]]))


def test_a_cube_out_of_the_frame_is_unseen_in_the_truth_and_in_the_perception(cameras):
    camera = cameras["puzzle-2"]
    placements = {"orange": CubePlacement(85, 70), "blue": CubePlacement(115, -400)}
    image, truth = camera.render(placements, CameraPose.looking_at((115, 70), 450, 0, 270))
    assert truth.hidden == ("blue",) and truth.state.unseen == ("blue",) and truth.state.by_slot == {"A": "orange"}
    # straight down: the focal length is the camera's (the board does not give it)
    seen = Perceiver(camera.layout, focal_px=camera.focal_px).perceive(image)
    assert (seen.by_slot, seen.unseen) == ({"A": "orange"}, ("blue",))


def test_the_arm_covers_at_most_one_board_marker_and_never_a_cubes_marker(cameras):
    import cv2

    camera = cameras["puzzle-5"]
    rng = np.random.default_rng(5)
    arms = 0
    for _ in range(30):
        board = PUZZLES["puzzle-5"].empty_board().place("red", "C")
        placements = camera.placements_for(board, rng)
        pose = camera.random_pose(rng, placements)
        arm = camera._occluder(placements, pose, rng)
        if arm is None:
            continue
        arms += 1
        for p in placements.values():
            assert cv2.intersectConvexConvex(arm, camera.marker_polygon(pose, p).astype(np.float32))[0] == 0
        assert len(camera._unblocked(pose, placements, arm)) >= 3
    assert arms >= 20


def test_realistic_noise_changes_the_image_but_not_the_state(cameras):
    camera = cameras["puzzle-3"]
    board = PUZZLES["puzzle-3"].empty_board().place(PUZZLES["puzzle-3"].cubes[0].name, "A")
    rng = np.random.default_rng(1)
    placements = camera.placements_for(board, rng)
    pose = camera.random_pose(rng, placements)
    clean, truth = camera.render(placements, pose, Noise(), np.random.default_rng(2), PuzzleState.of_board(board))
    noisy, _ = camera.render(placements, pose, Noise(gain=0.6, gradient=0.4, vignette=0.3, shadow=0.4, blur_px=1.0, read_noise=4,
                                                     shot_noise=0.4), np.random.default_rng(2), PuzzleState.of_board(board))
    assert clean.shape == noisy.shape == (480, 640, 3) and np.abs(clean.astype(int) - noisy.astype(int)).mean() > 10
    perceiver = Perceiver(camera.layout)
    assert perceiver.perceive(clean) == perceiver.perceive(noisy) == truth.state

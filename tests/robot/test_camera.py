"""Image sources: files in name order, a clear error when none is left; a device that does not
exist is refused."""

from __future__ import annotations

import pytest

from hrcopt.robot.camera import CameraError, ImageFolderCamera, OpenCVCamera
from hrcopt.robot.perception import Perceiver
from hrcopt.robot.synthetic import CameraPose

from .conftest import PUZZLES


def test_an_image_folder_gives_its_images_in_name_order_then_says_none_is_left(tmp_path, cameras):
    import cv2

    camera = cameras["puzzle-2"]
    boards = [PUZZLES["puzzle-2"].empty_board(), PUZZLES["puzzle-2"].empty_board().place("blue", "B")]
    for name, board in zip(("b.png", "a.png"), boards):
        image, _ = camera.render(camera.placements_for(board), CameraPose.looking_at((115, 70), 500, 10, 270))
        cv2.imwrite(str(tmp_path / name), image)
    (tmp_path / "notes.txt").write_text("not an image")
    folder = ImageFolderCamera(tmp_path)
    perceiver = Perceiver(camera.layout)
    assert folder.remaining == 2
    assert perceiver.perceive(folder.capture()).by_slot == {"B": "blue"}  # a.png first
    assert perceiver.perceive(folder.capture()).by_slot == {}
    with pytest.raises(CameraError, match="all 2 images of .* are used"):
        folder.capture()
    with pytest.raises(CameraError, match="no image folder"):
        ImageFolderCamera(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CameraError, match="no image .* in"):
        ImageFolderCamera(tmp_path / "empty")


def test_an_opencv_device_that_does_not_exist_is_refused():
    with pytest.raises(CameraError, match="cannot open the video device"):
        OpenCVCamera("/dev/no-such-camera")

"""The node's parts that need no ROS (:mod:`hrcopt.robot.node`): camera messages (raw of every
encoding, and compressed) become BGR arrays. The node itself runs end to end on ROS 1
(test_ros_node.py) and ROS 2 (test_ros2_node.py) through the same driver."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.robot.node import fill_compressed_msg, fill_image_msg, image_from_compressed, image_from_msg


class Header:
    frame_id = ""


class Msg:
    """A sensor_msgs/Image's or CompressedImage's fields (the conversions need no ROS)."""

    def __init__(self, width=0, height=0, encoding="", step=0, data=b""):
        self.header = Header()
        self.width, self.height, self.encoding, self.step, self.data = width, height, encoding, step, data
        self.format = ""


def test_camera_images_of_every_encoding_become_bgr_rows_padding_dropped():
    bgr = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    padded = np.zeros((2, 12), np.uint8)
    padded[:, :9] = bgr.reshape(2, 9)
    assert np.array_equal(image_from_msg(Msg(3, 2, "bgr8", 12, padded.tobytes())), bgr)
    assert np.array_equal(image_from_msg(Msg(3, 2, "rgb8", 9, bgr[:, :, ::-1].tobytes())), bgr)
    rgba = np.concatenate([bgr[:, :, ::-1], np.full((2, 3, 1), 255, np.uint8)], axis=2)
    assert np.array_equal(image_from_msg(Msg(3, 2, "rgba8", 12, rgba.tobytes())), bgr)
    assert image_from_msg(Msg(3, 2, "mono8", 3, bytes(6))).shape == (2, 3)
    assert np.array_equal(image_from_msg(fill_image_msg(Msg(), bgr)), bgr)
    with pytest.raises(HrcoptError, match="encoding '16UC1' is not supported"):
        image_from_msg(Msg(3, 2, "16UC1", 6, bytes(12)))
    with pytest.raises(HrcoptError, match="needs step >= 9 and 18 bytes, got step 9 and 10 bytes"):
        image_from_msg(Msg(3, 2, "bgr8", 9, bytes(10)))


def test_a_compressed_board_is_perceived_as_the_raw_one_and_garbage_is_one_error(layouts, cameras):
    """image_transport's compressed stream (JPEG) of a rendered board: the perceiver reads the
    same exact state as from the raw image."""
    from hrcopt.robot.perception import Perceiver, PuzzleState
    from hrcopt.robot.synthetic import Noise

    from .conftest import PUZZLES

    board = PUZZLES["puzzle-2"].empty_board().place("orange", "B")
    camera, rng = cameras["puzzle-2"], np.random.default_rng(5)
    placements = camera.placements_for(board, rng)
    image, _ = camera.render(placements, camera.random_pose(rng, placements), Noise.realistic(rng), rng, PuzzleState.of_board(board))
    msg = fill_compressed_msg(Msg(), image)
    assert msg.format == "bgr8; jpeg compressed bgr8" and bytes(msg.data[:2]) == b"\xff\xd8" and len(msg.data) < image.nbytes / 4
    perceiver = Perceiver(layouts["puzzle-2"])
    raw, compressed = perceiver.perceive(image), perceiver.perceive(image_from_compressed(msg))
    assert raw.exact and compressed.exact and compressed.by_slot == raw.by_slot == board.by_slot
    junk = Msg(data=b"junk")
    junk.format = "jpeg"
    with pytest.raises(HrcoptError, match="format 'jpeg' and 4 bytes could not be decoded; expected a JPEG or PNG image"):
        image_from_compressed(junk)

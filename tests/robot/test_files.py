"""The robot's files: a JSON document is written whole (no temporary file left) and read back;
each way a file fails to read is one error naming the file; an image file is read by OpenCV."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.robot.files import PerceptionError, read_image, read_json, write_json


def test_a_document_round_trips_and_leaves_no_temporary_file(tmp_path):
    path = write_json(tmp_path / "state.json", {"puzzle": "puzzle-2", "slots": {"A": "orange"}})
    assert read_json(path, "state file") == {"puzzle": "puzzle-2", "slots": {"A": "orange"}}
    assert [p.name for p in tmp_path.iterdir()] == ["state.json"]
    with pytest.raises(ValueError):
        write_json(tmp_path / "bad.json", {"x": float("nan")})  # JSON has no NaN: nothing is written
    assert [p.name for p in tmp_path.iterdir()] == ["state.json"]
    with pytest.raises(PerceptionError, match="the directory of .* does not exist"):
        write_json(tmp_path / "missing" / "state.json", {})


@pytest.mark.parametrize("content, message", [
    (None, "cannot read state file"),
    ("{not json", "is not valid JSON"),
    ("[1, 2]", "must hold a JSON object, got list"),
])
def test_a_bad_document_is_one_error_naming_the_file(tmp_path, content, message):
    path = tmp_path / "state.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(PerceptionError, match=message) as info:
        read_json(path, "state file")
    assert str(path) in str(info.value)


def test_an_image_file_is_read_as_bgr_and_a_file_that_is_not_one_is_refused(tmp_path):
    import cv2

    image = np.zeros((8, 12, 3), np.uint8)
    image[:, :, 2] = 255  # red in BGR
    assert cv2.imwrite(str(tmp_path / "red.png"), image)
    assert np.array_equal(read_image(tmp_path / "red.png"), image)
    (tmp_path / "notes.png").write_text("not an image")
    with pytest.raises(PerceptionError, match="not an image OpenCV can read"):
        read_image(tmp_path / "notes.png")
    with pytest.raises(PerceptionError, match="no image file"):
        read_image(tmp_path / "none.png")

"""The printed board (Supplementary Sec. 2): the layout read from the puzzle files, its checks,
and the PDF at true scale, read back by the robot's own perception."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest

from hrcopt.robot.board import BOARD_MARKER_IDS, BoardError, BoardLayout, board_figure, stickers_figure, write_board_pdf
from hrcopt.robot.perception import PerceptionError, Perceiver
from hrcopt.study.puzzles import Cube, Puzzle

from .conftest import PUZZLES


def test_every_shipped_puzzle_has_a_printable_board_with_cube_markers_from_10():
    for puzzle in PUZZLES.values():
        layout = BoardLayout.from_puzzle(puzzle)
        assert [layout.cube_marker_id(c.name) for c in puzzle.cubes] == list(range(10, 10 + puzzle.size))
        assert layout.cube_for_marker(10) == puzzle.cubes[0].name and layout.cube_for_marker(10 + puzzle.size) is None
        assert (layout.board_marker_mm, layout.cube_marker_mm, layout.width_mm, layout.height_mm) == (40, 30, 230, 140)


def test_board_marker_corners_are_in_arucos_order_with_the_top_towards_plus_y():
    layout = BoardLayout.from_puzzle(PUZZLES["puzzle-2"])
    corners = layout.board_marker_corners(2)  # centred at (width, height)
    assert corners.tolist() == [[210, 160], [250, 160], [250, 120], [210, 120]]


def _puzzle(positions, board=()):
    return Puzzle("p", "p", "study", ("A", "B"), (Cube("red", "A"), Cube("blue", "B")), positions, board)


@pytest.mark.parametrize("positions, board, message", [
    (None, (), "no slot positions"),
    (((60.0, 70.0), (90.0, 70.0)), (), "slots 'A' and 'B' are 30.0 mm apart; they must be at least 40 mm apart"),
    (((30.0, 35.0), (150.0, 70.0)), (), "lets a cube cover the board marker at \\(0, 0\\)"),
    (((10.0, 70.0), (150.0, 70.0)), (), "inside the working area"),
    (((60.0, 70.0), (150.0, 70.0)), (("depth_mm", 3.0),), "unknown \\[board\\] key 'depth_mm'"),
    (((60.0, 70.0), (150.0, 70.0)), (("cube_marker_mm", 45.0),), "must be smaller than the cube's top face"),
    (((60.0, 70.0), (150.0, 70.0)), (("tolerance_mm", -1.0),), "tolerance_mm must be > 0 mm, got -1"),
])
def test_a_board_that_cannot_be_perceived_is_refused_with_the_value(positions, board, message):
    with pytest.raises(BoardError, match=message):
        BoardLayout.from_puzzle(_puzzle(positions, board))


def test_the_pdf_has_the_sheet_and_the_stickers_on_a4_landscape_and_appears_whole(tmp_path):
    out = write_board_pdf(BoardLayout.from_puzzle(PUZZLES["puzzle-5"]), tmp_path / "board.pdf")
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    assert len(re.findall(rb"/Type /Page\b", data)) == 2
    boxes = {tuple(round(float(v)) for v in m.groups()) for m in re.finditer(rb"/MediaBox \[ ?0 0 ([\d.]+) ([\d.]+) ?\]", data)}
    assert boxes == {(842, 595)}  # A4 landscape in points: 297 x 210 mm
    assert [p.name for p in tmp_path.iterdir()] == ["board.pdf"]  # no temporary file left
    with pytest.raises(BoardError, match="must name a .pdf file"):
        write_board_pdf(BoardLayout.from_puzzle(PUZZLES["puzzle-5"]), tmp_path / "board.png")


def _raster(figure, dpi: int) -> np.ndarray:
    import cv2

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return cv2.imdecode(np.frombuffer(buffer.getvalue(), np.uint8), cv2.IMREAD_COLOR)


def test_the_printed_sheet_is_at_true_scale_and_the_robot_sees_the_empty_board():
    dpi = 150
    layout = BoardLayout.from_puzzle(PUZZLES["puzzle-2"])
    figure, _ = board_figure(layout)
    image = _raster(figure, dpi)
    perceiver = Perceiver(layout)
    markers = dict(perceiver.detect(image))
    assert set(markers) == set(BOARD_MARKER_IDS)
    px_per_mm = dpi / 25.4
    for pts in markers.values():
        side_mm = np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1).mean() / px_per_mm
        assert side_mm == pytest.approx(40.0, abs=0.3)
    # the board markers' centres are the working area's corners: 230 x 140 mm apart
    centres = {m: pts.mean(axis=0) / px_per_mm for m, pts in markers.items()}
    assert np.linalg.norm(centres[1] - centres[0]) == pytest.approx(230.0, abs=0.5)
    assert np.linalg.norm(centres[3] - centres[0]) == pytest.approx(140.0, abs=0.5)
    # the raster is the sheet seen square on from afar: no focal length can be estimated from it
    with pytest.raises(PerceptionError, match="square onto the board"):
        perceiver.perceive(image)
    state = Perceiver(layout, focal_px=1e6).perceive(image)
    assert state.slots == () and set(state.unseen) == {"orange", "blue"} and not state.ambiguous


def test_the_stickers_carry_each_cubes_marker_at_30_mm():
    dpi = 150
    layout = BoardLayout.from_puzzle(PUZZLES["puzzle-5"])
    markers = dict(Perceiver(layout).detect(_raster(stickers_figure(layout), dpi)))
    assert set(markers) == set(range(10, 15))
    for pts in markers.values():
        assert np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1).mean() / (dpi / 25.4) == pytest.approx(30.0, abs=0.3)

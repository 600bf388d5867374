"""The printed board and the cubes the robot perceives (Supplementary Sec. 2, Fig. S1: "Nao's
camera captures the markers, then using the Aruco library (Garrido-Jurado et al., 2014), we can
estimate the pose of the cubes").

One data file per board: the puzzle file (:mod:`hrcopt.study.puzzles`) with its ``[[slots]]``
tables and its ``[board]`` table. The conventions:

* ArUco dictionary ``DICT_4X4_50``;
* four board markers, ids 0-3, ``board_marker_mm`` (40 mm) wide, centred at the corners of the
  working area (``width_mm`` x ``height_mm``): marker 0 at (0, 0), 1 at (width, 0), 2 at
  (width, height), 3 at (0, height). They define the board frame in millimetres: x from marker 0
  to marker 1, y from marker 0 to marker 3, z up from the sheet; each is printed with its top
  edge towards +y;
* the cube listed k-th in the puzzle file (from 0) carries marker 10 + k, ``cube_marker_mm``
  (30 mm) wide, on its top face, ``cube_mm`` (40 mm) above the sheet;
* a cube is in a slot when its marker's centre is within ``tolerance_mm`` of the slot's centre;
  within ``tolerance_mm + margin_mm`` but not within ``tolerance_mm`` the robot says it is
  unsure rather than guess (:mod:`hrcopt.robot.perception`).

``hrcopt board print PUZZLE --out board.pdf`` writes the sheet and the cube stickers at true
scale (:func:`write_board_pdf`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.files import atomic_write
from hrcopt.study.puzzles import Puzzle

DICTIONARY = "DICT_4X4_50"
#: the number of ids in DICT_4X4_50
DICTIONARY_SIZE = 50
BOARD_MARKER_IDS = (0, 1, 2, 3)
CUBE_MARKER_BASE = 10
#: the numbers a ``[board]`` table may set, with their defaults
BOARD_DEFAULTS: Mapping[str, float] = {
    "width_mm": 230.0, "height_mm": 140.0, "board_marker_mm": 40.0, "cube_marker_mm": 30.0, "cube_mm": 40.0,
    "tolerance_mm": 12.0, "margin_mm": 6.0,
}
#: paper sizes (width, height in mm, landscape) a board may be printed on
PAPER_MM: Mapping[str, tuple[float, float]] = {"a4": (297.0, 210.0), "letter": (279.4, 215.9), "a3": (420.0, 297.0)}
#: the blank border a printer needs around what it prints
PRINT_MARGIN_MM = 8.0
#: the height of the title line at the top of a page
TITLE_MM = 6.0


class BoardError(HrcoptError):
    """A board that cannot be printed or perceived (no slot positions, slots too close...)."""


@dataclass(frozen=True)
class BoardLayout:
    """The geometry of a puzzle's printed board, in the board frame (millimetres)."""

    puzzle: Puzzle
    width_mm: float
    height_mm: float
    board_marker_mm: float
    cube_marker_mm: float
    cube_mm: float
    tolerance_mm: float
    margin_mm: float

    @classmethod
    def from_puzzle(cls, puzzle: Puzzle) -> BoardLayout:
        """The board of ``puzzle`` (its ``[[slots]]`` and ``[board]`` tables), checked: a bad
        value raises :class:`BoardError` naming the puzzle, the value and what is expected."""
        if puzzle.slot_positions is None:
            raise BoardError(f"puzzle {puzzle.id!r} has no slot positions; give its slots as [[slots]] tables with name, x_mm, y_mm")
        numbers = dict(BOARD_DEFAULTS)
        for key, value in puzzle.board:
            if key not in BOARD_DEFAULTS:
                raise BoardError(f"puzzle {puzzle.id!r}: unknown [board] key {key!r}; expected one of {', '.join(BOARD_DEFAULTS)}")
            numbers[key] = value
        layout = cls(puzzle, **numbers)
        layout._check()
        return layout

    def _check(self) -> None:
        where = f"puzzle {self.puzzle.id!r}"
        for key in BOARD_DEFAULTS:
            value = getattr(self, key)
            if not (value > 0 or (key == "margin_mm" and value == 0)):
                raise BoardError(f"{where}: [board] {key} must be {'>= 0' if key == 'margin_mm' else '> 0'} mm, got {value:g}")
        if self.cube_marker_mm >= self.cube_mm:
            raise BoardError(f"{where}: the cube marker ({self.cube_marker_mm:g} mm) must be smaller than the cube's top face ({self.cube_mm:g} mm)")
        if CUBE_MARKER_BASE + self.puzzle.size > DICTIONARY_SIZE:
            raise BoardError(f"{where}: {self.puzzle.size} cubes need marker ids up to {CUBE_MARKER_BASE + self.puzzle.size - 1}; "
                             f"{DICTIONARY} has ids 0-{DICTIONARY_SIZE - 1}")
        half = self.cube_mm / 2
        reach = (self.board_marker_mm + self.cube_mm) / 2
        for name, (x, y) in self.slots.items():
            if not (half <= x <= self.width_mm - half and half <= y <= self.height_mm - half):
                raise BoardError(f"{where}: slot {name!r} at ({x:g}, {y:g}) mm must hold a {self.cube_mm:g} mm cube inside the "
                                 f"working area 0..{self.width_mm:g} x 0..{self.height_mm:g} mm")
            for mx, my in self.board_marker_centres:
                if abs(x - mx) < reach and abs(y - my) < reach:
                    raise BoardError(f"{where}: slot {name!r} at ({x:g}, {y:g}) mm lets a cube cover the board marker at ({mx:g}, {my:g}) mm")
        names = list(self.slots)
        apart = max(self.cube_mm, 2 * (self.tolerance_mm + self.margin_mm))
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                d = math.dist(self.slots[a], self.slots[b])
                if d < apart:
                    raise BoardError(f"{where}: slots {a!r} and {b!r} are {d:.1f} mm apart; they must be at least {apart:g} mm apart "
                                     f"(a cube, and twice tolerance_mm + margin_mm)")

    # -- geometry ---------------------------------------------------------------------------
    @property
    def slots(self) -> dict[str, tuple[float, float]]:
        """Slot name -> centre (x_mm, y_mm) in the board frame."""
        return dict(zip(self.puzzle.slots, self.puzzle.slot_positions or ()))

    @property
    def board_marker_centres(self) -> tuple[tuple[float, float], ...]:
        w, h = self.width_mm, self.height_mm
        return ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))

    def board_marker_corners(self, marker_id: int) -> np.ndarray:
        """The 4 corners (4 x 2, mm) of board marker ``marker_id`` in ArUco's order: the
        printed marker's top-left, top-right, bottom-right, bottom-left (its top towards +y)."""
        cx, cy = self.board_marker_centres[BOARD_MARKER_IDS.index(marker_id)]
        return square_corners(cx, cy, self.board_marker_mm)

    def cube_marker_id(self, cube: str) -> int:
        """10 + the cube's index in the puzzle file."""
        return CUBE_MARKER_BASE + [c.name for c in self.puzzle.cubes].index(self.puzzle.cube(cube).name)

    def cube_for_marker(self, marker_id: int) -> str | None:
        k = marker_id - CUBE_MARKER_BASE
        return self.puzzle.cubes[k].name if 0 <= k < self.puzzle.size else None

    def on_working_area(self, x: float, y: float, margin: float = 0.0) -> bool:
        return -margin <= x <= self.width_mm + margin and -margin <= y <= self.height_mm + margin


def square_corners(cx: float, cy: float, side: float) -> np.ndarray:
    """A marker's corners in ArUco's order (top-left, top-right, bottom-right, bottom-left of
    the marker as drawn) for a marker centred at (cx, cy) with its top towards +y."""
    s = side / 2
    return np.array([[cx - s, cy + s], [cx + s, cy + s], [cx + s, cy - s], [cx - s, cy - s]], dtype=np.float64)


def aruco_dictionary():
    """OpenCV's ``DICT_4X4_50`` (imported here: OpenCV is needed only by the robot's side)."""
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))


def marker_image(marker_id: int, pixels_per_module: int = 50) -> np.ndarray:
    """The marker (black border included, no white margin) as a greyscale uint8 image of
    6 x ``pixels_per_module`` pixels a side."""
    import cv2

    if not 0 <= marker_id < DICTIONARY_SIZE:
        raise BoardError(f"marker id must be in 0..{DICTIONARY_SIZE - 1} ({DICTIONARY}), got {marker_id}")
    return cv2.aruco.generateImageMarker(aruco_dictionary(), marker_id, 6 * pixels_per_module)


# -- printing -------------------------------------------------------------------------------
def paper_size(layout: BoardLayout, paper: str | None = None) -> tuple[str, tuple[float, float]]:
    """The paper (name, landscape width and height in mm) the board is printed on: ``paper`` or,
    when None, the smallest of A4, A3 that holds the working area, its markers and a printer's
    margin."""
    need = (layout.width_mm + layout.board_marker_mm + 2 * PRINT_MARGIN_MM,
            layout.height_mm + layout.board_marker_mm + 2 * PRINT_MARGIN_MM + TITLE_MM)
    names = [paper.lower()] if paper is not None else ["a4", "a3"]
    for name in names:
        if name not in PAPER_MM:
            raise BoardError(f"unknown paper {paper!r}; expected one of {', '.join(PAPER_MM)}")
        w, h = PAPER_MM[name]
        if need[0] <= w and need[1] <= h:
            return name, (w, h)
    raise BoardError(f"puzzle {layout.puzzle.id!r}: a board of {layout.width_mm:g} x {layout.height_mm:g} mm with its markers needs "
                     f"{need[0]:.0f} x {need[1]:.0f} mm of paper; {' or '.join(n.upper() for n in names)} is too small")


def _page(size_mm: tuple[float, float]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_mm[0] / 25.4, size_mm[1] / 25.4))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, size_mm[0])
    ax.set_ylim(0, size_mm[1])
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def _draw_marker(ax, marker_id: int, cx: float, cy: float, side: float) -> None:
    s = side / 2
    ax.imshow(marker_image(marker_id), cmap="gray", vmin=0, vmax=255, extent=(cx - s, cx + s, cy - s, cy + s),
              interpolation="nearest", zorder=3)


def board_figure(layout: BoardLayout, paper: str | None = None):
    """The board sheet at true scale: one millimetre of the figure is one millimetre of paper.
    The board frame's origin (marker 0's centre) is placed so that the working area is centred
    on the page; returns (figure, origin_on_page_mm)."""
    from matplotlib.patches import Rectangle

    name, size = paper_size(layout, paper)
    fig, ax = _page(size)
    ox = (size[0] - layout.width_mm) / 2
    oy = PRINT_MARGIN_MM + (size[1] - 2 * PRINT_MARGIN_MM - TITLE_MM - layout.height_mm) / 2
    ax.add_patch(Rectangle((ox, oy), layout.width_mm, layout.height_mm, fill=False, lw=0.4, ec="#999999"))
    for marker_id, (cx, cy) in zip(BOARD_MARKER_IDS, layout.board_marker_centres):
        _draw_marker(ax, marker_id, ox + cx, oy + cy, layout.board_marker_mm)
    for slot, (x, y) in layout.slots.items():
        c = layout.cube_mm
        ax.add_patch(Rectangle((ox + x - c / 2, oy + y - c / 2), c, c, fill=False, lw=0.6, ec="#555555", ls=(0, (3, 2))))
        ax.plot([ox + x - 3, ox + x + 3], [oy + y, oy + y], lw=0.4, color="#555555")
        ax.plot([ox + x, ox + x], [oy + y - 3, oy + y + 3], lw=0.4, color="#555555")
        ax.text(ox + x - c / 2 + 2, oy + y + c / 2 - 2, slot, fontsize=9, va="top", ha="left", color="#333333")
    ax.text(size[0] / 2, size[1] - PRINT_MARGIN_MM, f"hrcopt board {layout.puzzle.id} ({layout.puzzle.name}): {DICTIONARY}, "
            f"markers 0-3 {layout.board_marker_mm:g} mm; print at 100 % (actual size) on {name.upper()}",
            fontsize=7, ha="center", va="top", color="#333333")
    bar_y = oy - layout.board_marker_mm / 2 + 4
    bar_x = size[0] / 2 - 50
    if bar_y - 4 > PRINT_MARGIN_MM / 2:
        ax.plot([bar_x, bar_x + 100], [bar_y, bar_y], lw=0.6, color="black")
        for t in range(0, 101, 10):
            ax.plot([bar_x + t, bar_x + t], [bar_y, bar_y + (2.5 if t % 50 else 4)], lw=0.4, color="black")
        ax.text(bar_x + 50, bar_y - 1.5, "100 mm: check with a ruler", fontsize=6, ha="center", va="top")
    return fig, (ox, oy)


def stickers_figure(layout: BoardLayout, paper: str | None = None):
    """The cube stickers at true scale: for each cube a square as large as its top face (cut
    along the dashed line) with its marker (10 + the cube's index) centred, and its name."""
    from matplotlib.patches import Rectangle

    _, size = paper_size(layout, paper)
    fig, ax = _page(size)
    pitch = layout.cube_mm + 22.0
    per_row = max(1, int((size[0] - 2 * PRINT_MARGIN_MM) // pitch))
    ax.text(size[0] / 2, size[1] - PRINT_MARGIN_MM, f"hrcopt cube stickers {layout.puzzle.id}: {DICTIONARY}, "
            f"markers {layout.cube_marker_mm:g} mm on {layout.cube_mm:g} mm cubes; print at 100 % (actual size)",
            fontsize=7, ha="center", va="top", color="#333333")
    for k, cube in enumerate(layout.puzzle.cubes):
        row, col = divmod(k, per_row)
        cx = PRINT_MARGIN_MM + 11.0 + layout.cube_mm / 2 + col * pitch
        cy = size[1] - PRINT_MARGIN_MM - 20.0 - layout.cube_mm / 2 - row * (pitch + 6)
        c = layout.cube_mm
        ax.add_patch(Rectangle((cx - c / 2, cy - c / 2), c, c, fill=False, lw=0.4, ec="#888888", ls=(0, (2, 2))))
        _draw_marker(ax, layout.cube_marker_id(cube.name), cx, cy, layout.cube_marker_mm)
        ax.add_patch(Rectangle((cx - c / 2, cy - c / 2 - 9), 6, 6, color=cube.colour, lw=0))
        ax.text(cx - c / 2 + 8, cy - c / 2 - 6, f"{cube.name} (id {layout.cube_marker_id(cube.name)})", fontsize=7, va="center")
    return fig


def write_board_pdf(layout: BoardLayout, out: str | Path, paper: str | None = None) -> Path:
    """Write the board sheet (page 1) and the cube stickers (page 2) as one PDF at true scale;
    the file appears whole or not at all (written beside it, then renamed)."""
    from matplotlib.backends.backend_pdf import PdfPages

    out = Path(out)
    if out.suffix.lower() != ".pdf":
        raise BoardError(f"--out must name a .pdf file, got {str(out)!r}")
    if not out.parent.is_dir():
        raise BoardError(f"the directory of {str(out)!r} does not exist")
    board, _ = board_figure(layout, paper)
    stickers = stickers_figure(layout, paper)

    def write(tmp: Path) -> None:
        with PdfPages(tmp, metadata={"Title": f"hrcopt board {layout.puzzle.id}", "Creator": "hrcopt"}) as pdf:
            pdf.savefig(board)
            pdf.savefig(stickers)

    return atomic_write(out, write)

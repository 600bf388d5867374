"""Perception (Supplementary Sec. 2, Fig. S1): from one camera image to the state of the puzzle,
and from two successive states to the human's action of the iteration (Eq. 10, by the puzzle's
move rules, :mod:`hrcopt.tasks.assembly.moves`).

The robot's camera sees the ArUco markers (Garrido-Jurado et al., 2014; OpenCV's
``cv2.aruco.ArucoDetector`` with ``DICT_4X4_50``). The board markers 0-3
(:mod:`hrcopt.robot.board`) give the homography of the board plane; with a calibration file
the camera matrix and lens distortion are known, otherwise the focal length is estimated from
that homography (principal point at the image centre, square pixels: the single-view
constraints of Zhang, 2000); a view square onto the board does not determine it, and is refused with a request
for a calibration file). The pose then gives the plane of the cubes' top faces, where each
cube's marker lies, so that a cube seen from the side is not placed where its top's image
falls on the sheet.

A cube is in a slot when its marker centre is within ``tolerance_mm`` of the slot's centre;
off the board when it lies outside the working area (beyond ``margin_mm``), standing or held:
a marker measured above the cubes' tops is placed over the point it lies above; anything else is
*ambiguous* and reported with its reason, never guessed: a cube near a slot but not within the
tolerance, on the board in no slot, held over the board, two cubes in one slot, a marker seen
twice, a marker too small for a cube's top, too few board markers. A cube whose marker is not detected is
*unseen*. Only a state with nothing ambiguous and nothing unseen is *exact*.

A state is decided on only once the board has *settled* (:class:`Settling`): seen the same,
exact, in consecutive frames over a settle time. A hand moving over the board, or a cube carried
across it, changes what the camera sees from frame to frame; a cube carried a few millimetres
above a slot, which one frame cannot tell from a placed one, does not stay there for a second.

:func:`identify_action` compares two states: ``g`` (a cube placed where the solution puts it),
``w`` (nothing changed), ``b`` (a cube placed where it does not belong), or ``illegal`` (two
cubes placed, a cube removed or moved by the human...) or ``unsure`` (a state that is not
exact). Images and state files are read by :mod:`hrcopt.robot.files`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.robot.board import BOARD_MARKER_IDS, BoardLayout, aruco_dictionary
from hrcopt.robot.files import PerceptionError, read_json, write_json
from hrcopt.study.puzzles import Puzzle, PuzzleBoard
from hrcopt.tasks.assembly.moves import HumanAction, identify_move

#: fewest board markers that define the board plane
MIN_BOARD_MARKERS = 3
#: largest RMS disagreement (px) between the board markers' corners and one homography
MAX_BOARD_REPROJECTION_PX = 3.0
#: a cube's marker, mapped onto the plane of the cubes' tops, must measure as one that lies in
#: that plane to within this height (mm): a larger marker is nearer the camera, a cube held above
#: the board (25 mm above its top plane measures ~4 % larger from 600 mm), never a placed cube;
#: it leaves the board unsure when it is over the board, and is off the board when it is not
HELD_MM = 8.0
#: ... and measure no less than this share of cube_marker_mm (a marker that is too small is not
#: a cube's top on this board)
MARKER_SIZE_TOLERANCE = 0.2
#: least perspective (largest over smallest projective scale across the board markers, less 1)
#: from which the focal length is estimated: below it (a camera within ~5 degrees of looking
#: straight down) the estimate is noise, e.g. 82,459 px for a true 606 px
MIN_PERSPECTIVE = 0.03
#: the settle rule's defaults (:class:`Settling`): the board seen the same, exact, in at least
#: MIN_FRAMES consecutive frames spanning at least SETTLE_S seconds (a person's hand carrying a cube
#: moves it by tens of millimetres, out of a slot's tolerance, within a second)
SETTLE_S, MIN_FRAMES = 1.0, 3
#: the settle time is met to within this (s): frame times read back from a recording's stamps
STAMP_TOLERANCE_S = 1e-3


# -- camera calibration ----------------------------------------------------------------------
@dataclass(frozen=True)
class CameraCalibration:
    """A camera's intrinsics: the 3 x 3 camera matrix K, the distortion coefficients (OpenCV's
    k1, k2, p1, p2, k3) and the image size they were measured at."""

    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    image_size: tuple[int, int]
    rms_px: float | None = None

    def __post_init__(self) -> None:
        k = np.asarray(self.camera_matrix, dtype=np.float64)
        d = np.asarray(self.dist_coeffs, dtype=np.float64).ravel()
        if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
            raise PerceptionError(f"camera_matrix must be a 3 x 3 matrix of finite numbers with positive focal lengths, got {k.tolist()}")
        if d.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(d)):
            raise PerceptionError(f"dist_coeffs must be 4, 5, 8, 12 or 14 finite numbers (OpenCV), got {d.tolist()}")
        w, h = self.image_size
        if int(w) <= 0 or int(h) <= 0:
            raise PerceptionError(f"image_size must be two positive integers, got {self.image_size!r}")
        object.__setattr__(self, "camera_matrix", k)
        object.__setattr__(self, "dist_coeffs", d)
        object.__setattr__(self, "image_size", (int(w), int(h)))

    def as_dict(self) -> dict:
        return {"camera_matrix": self.camera_matrix.tolist(), "dist_coeffs": self.dist_coeffs.tolist(),
                "image_size": list(self.image_size), "rms_px": self.rms_px}

    def save(self, path: str | Path) -> Path:
        return write_json(path, self.as_dict())

    @classmethod
    def load(cls, path: str | Path) -> CameraCalibration:
        return cls.from_dict(read_json(path, "calibration file"), str(path))

    @classmethod
    def from_dict(cls, doc: Mapping, source: str) -> CameraCalibration:
        """A calibration written by :meth:`as_dict` (``source`` names where it was read)."""
        try:
            return cls(np.array(doc["camera_matrix"], dtype=np.float64), np.array(doc["dist_coeffs"], dtype=np.float64),
                       tuple(doc["image_size"]), doc.get("rms_px"))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, HrcoptError):
                raise PerceptionError(f"{source}: {exc}") from None
            raise PerceptionError(f"{source}: a calibration file needs camera_matrix (3 x 3), dist_coeffs and image_size ({exc})") from None


# -- states --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CubeSighting:
    """One cube's marker as seen: where its centre lies on the board (mm) and what that means:
    ``where`` is ``slot`` (then ``slot``), ``off_board`` or ``ambiguous`` (then ``reason``)."""

    cube: str
    marker_id: int
    x_mm: float
    y_mm: float
    where: str
    slot: str | None = None
    distance_mm: float | None = None
    reason: str = ""


@dataclass(frozen=True)
class PuzzleState:
    """The puzzle as the robot perceives it: ``slots`` (slot, cube) pairs; cubes ``off_board``;
    cubes ``unseen``; ``ambiguous`` (what, why) pairs; the board markers seen."""

    puzzle_id: str
    slots: tuple[tuple[str, str], ...] = ()
    off_board: tuple[str, ...] = ()
    unseen: tuple[str, ...] = ()
    ambiguous: tuple[tuple[str, str], ...] = ()
    board_markers: tuple[int, ...] = ()
    sightings: tuple[CubeSighting, ...] = field(default=(), compare=False)
    reprojection_px: float | None = field(default=None, compare=False)
    focal_px: float | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # one state, one value: the order things were found in does not matter
        object.__setattr__(self, "slots", tuple(sorted(self.slots)))
        for name in ("off_board", "unseen", "ambiguous", "board_markers"):
            object.__setattr__(self, name, tuple(sorted(getattr(self, name))))

    @property
    def exact(self) -> bool:
        """Every cube seen and placed without doubt (in a slot, or off the board)."""
        return not self.ambiguous and not self.unseen

    @property
    def by_slot(self) -> dict[str, str]:
        return dict(self.slots)

    def board(self, puzzle: Puzzle) -> PuzzleBoard:
        """The concrete board of :mod:`hrcopt.study.puzzles` (an exact state only)."""
        if puzzle.id != self.puzzle_id:
            raise PerceptionError(f"the state is of puzzle {self.puzzle_id!r}, not {puzzle.id!r}")
        if not self.exact:
            raise PerceptionError(f"the state is not exact: {self.describe()}")
        return PuzzleBoard.from_positions(puzzle, self.slots)

    def describe(self) -> str:
        """One line: what is where, what is unseen, what is ambiguous and why."""
        parts = [", ".join(f"{c} in {s}" for s, c in self.slots) or "no cube in a slot"]
        if self.off_board:
            parts.append(f"off the board: {', '.join(self.off_board)}")
        if self.unseen:
            parts.append(f"not seen: {', '.join(self.unseen)}")
        if self.ambiguous:
            parts.append("unsure: " + "; ".join(f"{what}: {why}" for what, why in self.ambiguous))
        return "; ".join(parts)

    def as_dict(self) -> dict:
        return {
            "puzzle": self.puzzle_id, "exact": self.exact,
            "slots": {s: c for s, c in self.slots}, "off_board": list(self.off_board), "unseen": list(self.unseen),
            "ambiguous": [{"what": w, "why": y} for w, y in self.ambiguous], "board_markers": list(self.board_markers),
            "cubes": [{"cube": s.cube, "marker": s.marker_id, "x_mm": round(s.x_mm, 2), "y_mm": round(s.y_mm, 2), "where": s.where,
                       "slot": s.slot, "distance_mm": None if s.distance_mm is None else round(s.distance_mm, 2), "reason": s.reason}
                      for s in self.sightings],
            "reprojection_px": None if self.reprojection_px is None else round(self.reprojection_px, 3),
            "focal_px": None if self.focal_px is None else round(self.focal_px, 1),
        }

    @classmethod
    def from_dict(cls, doc: Mapping, puzzle: Puzzle, source: str = "<state>") -> PuzzleState:
        """A state written by :meth:`as_dict` (``hrcopt perceive --json``), checked against
        ``puzzle``: its cubes and slots must be the puzzle's."""
        try:
            if doc["puzzle"] != puzzle.id:
                raise PerceptionError(f"{source}: the state is of puzzle {doc['puzzle']!r}, not {puzzle.id!r}")
            slots = tuple((str(s), str(c)) for s, c in dict(doc["slots"]).items())
            off = tuple(str(c) for c in doc.get("off_board", ()))
            unseen = tuple(str(c) for c in doc.get("unseen", ()))
            ambiguous = tuple((str(a["what"]), str(a["why"])) for a in doc.get("ambiguous", ()))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise PerceptionError(f"{source}: a state needs puzzle, slots, off_board, unseen and ambiguous "
                                  f"(as written by 'hrcopt perceive --json'); {exc!r}") from None
        cubes = [c.name for c in puzzle.cubes]
        for s, c in slots:
            if s not in puzzle.slots:
                raise PerceptionError(f"{source}: unknown slot {s!r}; expected one of {', '.join(puzzle.slots)}")
            if c not in cubes:
                raise PerceptionError(f"{source}: unknown cube {c!r}; expected one of {', '.join(cubes)}")
        for c in (*off, *unseen):
            if c not in cubes:
                raise PerceptionError(f"{source}: unknown cube {c!r}; expected one of {', '.join(cubes)}")
        return cls(puzzle.id, slots, off, unseen, ambiguous, tuple(int(m) for m in doc.get("board_markers", ())))

    @classmethod
    def of_board(cls, board: PuzzleBoard) -> PuzzleState:
        """The exact state of a concrete board: its placed cubes, the others off the board."""
        return cls(board.puzzle.id, tuple(board.positions), tuple(board.free_cubes), (), (), BOARD_MARKER_IDS)


# -- a settled board -----------------------------------------------------------------------------
def settle_parameters(settle_s: object, min_frames: object, names: tuple[str, str] = ("settle", "min_frames")) -> tuple[float, int]:
    """The settle rule's parameters, checked: ``settle_s`` a number of seconds in [0, 60],
    ``min_frames`` a whole number of frames in [1, 100] (``names``: what the user calls them)."""
    if isinstance(settle_s, bool) or not isinstance(settle_s, int | float) or not 0 <= settle_s <= 60:
        raise PerceptionError(f"{names[0]} must be a number of seconds in [0, 60], got {settle_s!r}")
    if isinstance(min_frames, bool) or not isinstance(min_frames, int) or not 1 <= min_frames <= 100:
        raise PerceptionError(f"{names[1]} must be a whole number of frames in [1, 100], got {min_frames!r}")
    return float(settle_s), int(min_frames)


class Settling:
    """The board as it settles in a stream of perceived frames (the module's doc): :meth:`add`
    each frame's state with its time, in order; the board is settled once the same exact state
    (cubes in the same slots, the same cubes off the board) is seen in at least ``min_frames``
    consecutive frames spanning at least ``settle_s`` seconds. A frame that is not exact, or
    shows another board, starts the count again."""

    def __init__(self, settle_s: float = SETTLE_S, min_frames: int = MIN_FRAMES) -> None:
        self.settle_s, self.min_frames = settle_parameters(settle_s, min_frames)
        self._run: list[float] = []  # the times of the consecutive frames showing the newest exact board
        self._last: PuzzleState | None = None

    def add(self, state: PuzzleState, stamp_s: float) -> PuzzleState | None:
        """Add the state of the frame taken at ``stamp_s`` (seconds); the settled state (the
        newest frame's), or None while the board is not settled."""
        if not state.exact:
            self._run, self._last = [], None
            return None
        if self._last is None or (state.slots, state.off_board) != (self._last.slots, self._last.off_board):
            self._run = []
        self._run.append(stamp_s)
        self._last = state
        return self.settled

    @property
    def settled(self) -> PuzzleState | None:
        """The newest frame's state when the board has settled, else None."""
        run = self._run
        if len(run) < self.min_frames or run[-1] - run[0] < self.settle_s - STAMP_TOLERANCE_S:
            return None
        return self._last


# -- the human's action ---------------------------------------------------------------------------
def identify_action(previous: PuzzleState | PuzzleBoard | Mapping[str, str], current: PuzzleState, puzzle: Puzzle) -> HumanAction:
    """The human's action between two states of ``puzzle`` (Eq. 10), by the puzzle's move rules
    (:func:`hrcopt.tasks.assembly.moves.identify_move`): nothing changed, ``w``; one free cube
    placed in an empty slot, ``g`` if the slot is its solution (Sec. 5.1.3) else ``b``; anything
    else is ``illegal``; a state that is not exact gives ``unsure``."""
    if isinstance(previous, PuzzleState):
        if not previous.exact:
            return HumanAction("unsure", reason=f"the previous state is not exact ({previous.describe()})")
        before = previous.by_slot
    elif isinstance(previous, PuzzleBoard):
        before = previous.by_slot
    else:
        before = dict(previous)
    if current.puzzle_id != puzzle.id:
        raise PerceptionError(f"the state is of puzzle {current.puzzle_id!r}, not {puzzle.id!r}")
    if not current.exact:
        return HumanAction("unsure", reason=current.describe())
    return identify_move({c.name: c.slot for c in puzzle.cubes}, puzzle.slots, before, current.by_slot)


# -- geometry ---------------------------------------------------------------------------------
def focal_from_homography(homography: np.ndarray, principal_point: tuple[float, float], board_points: np.ndarray) -> float | None:
    """The focal length (px) that makes the board's homography a rotation and a translation,
    for square pixels and a known principal point (Zhang, 2000: h1' w h2 = 0 and
    h1' w h1 = h2' w h2 with w = K^-T K^-1). None when the view does not determine it: the
    perspective across ``board_points`` (the board markers' corners, mm), the ratio of the
    largest to the smallest projective scale, exceeds 1 by less than :data:`MIN_PERSPECTIVE`
    (a view nearly square to the board, where any focal length fits the markers' corners to
    within their noise)."""
    w = np.column_stack([board_points, np.ones(len(board_points))]) @ homography[2]
    if np.any(w <= 0) or w.max() / w.min() - 1.0 < MIN_PERSPECTIVE:
        return None
    cx, cy = principal_point
    h = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, 1.0]]) @ homography
    h = h / np.linalg.norm(h[:, :2])
    h1, h2 = h[:, 0], h[:, 1]
    a = np.array([h1[0] * h2[0] + h1[1] * h2[1], h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2])
    b = -np.array([h1[2] * h2[2], h1[2] ** 2 - h2[2] ** 2])
    # weight each constraint by how much it says about the focal length
    denom = float(a @ a)
    if denom == 0:
        return None
    inv_f2 = float(a @ b) / denom
    if not math.isfinite(inv_f2) or inv_f2 <= 0:
        return None
    return 1.0 / math.sqrt(inv_f2)


def board_pose(homography: np.ndarray, camera_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The board's rotation R (columns r1, r2, r3 in the camera frame) and translation t (mm)
    from its homography H ~ K [r1 r2 t] (the board in front of the camera: t_z > 0)."""
    m = np.linalg.solve(camera_matrix, homography)
    scale = 2.0 / (np.linalg.norm(m[:, 0]) + np.linalg.norm(m[:, 1]))
    if m[2, 2] < 0:
        scale = -scale
    r1, r2, t = m[:, 0] * scale, m[:, 1] * scale, m[:, 2] * scale
    r3 = np.cross(r1, r2)
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, r3]))
    rotation = u @ vt
    if np.linalg.det(rotation) < 0:
        rotation = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return rotation, t


def plane_homography(camera_matrix: np.ndarray, rotation: np.ndarray, t: np.ndarray, height_mm: float) -> np.ndarray:
    """The homography from the plane z = ``height_mm`` of the board frame to the image."""
    return camera_matrix @ np.column_stack([rotation[:, 0], rotation[:, 1], height_mm * rotation[:, 2] + t])


def marker_centre(corners: np.ndarray) -> np.ndarray:
    """The image of a square marker's centre: the intersection of its diagonals (exact under
    perspective, unlike the mean of the corners)."""
    p0, p1, p2, p3 = (np.append(c, 1.0) for c in corners)
    x = np.cross(np.cross(p0, p2), np.cross(p1, p3))
    if abs(x[2]) < 1e-12:
        return corners.mean(axis=0)
    return x[:2] / x[2]


def side_px(corners: np.ndarray) -> float:
    """A quadrilateral's mean side."""
    return float(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).mean())


def grown(corners: np.ndarray, edge_px: float) -> np.ndarray:
    """A square marker's corners with each edge moved out by ``edge_px`` (its corners along
    the diagonals by sqrt(2) times that)."""
    out = corners - marker_centre(corners)
    return corners + out / np.linalg.norm(out, axis=1, keepdims=True) * edge_px * math.sqrt(2)


def to_plane(h_inv: np.ndarray, points: np.ndarray) -> np.ndarray:
    p = np.column_stack([points, np.ones(len(points))]) @ h_inv.T
    return p[:, :2] / p[:, 2:3]


# -- the perceiver ------------------------------------------------------------------------------
class Perceiver:
    """From an image (BGR or greyscale) to the :class:`PuzzleState` of ``layout``'s puzzle.

    ``calibration`` (optional) gives the camera matrix and distortion; without it the focal
    length is ``focal_px`` when given, else estimated from the board, and a view that does not
    determine it (square onto the board) raises PerceptionError asking for a calibration."""

    def __init__(self, layout: BoardLayout, calibration: CameraCalibration | None = None, focal_px: float | None = None) -> None:
        import cv2

        self.layout = layout
        self.calibration = calibration
        if focal_px is not None and not (isinstance(focal_px, int | float) and math.isfinite(focal_px) and focal_px > 0):
            raise PerceptionError(f"focal_px must be a positive number of pixels, got {focal_px!r}")
        self.focal_px = focal_px
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # refine each corner over half a bit cell around it (up to 8 px; OpenCV's default 0.3 is ~1 px on a
        # 25 px marker, too little for a blurred edge): a placed cube's marker then measures its height on the
        # cubes' top plane to sd 2.3 mm, not 4.4 (tuned on the synthetic camera's scenes: 0.8 cells reaches into
        # the marker's bits and biases it)
        parameters.relativeCornerRefinmentWinSize = 0.5
        parameters.cornerRefinementWinSize = 8
        # read each bit from the middle of its cell, over more pixels: blurred, tilted markers
        # of 20-40 px decode (tuned on the synthetic camera's scenes; no false detection)
        parameters.perspectiveRemovePixelPerCell = 8
        parameters.perspectiveRemoveIgnoredMarginPerCell = 0.25
        parameters.polygonalApproxAccuracyRate = 0.05
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(), parameters)
        # a second look, only when a cube's marker or a needed board marker is missing: a finer threshold, closer
        # to the image's edge, a tighter polygon fit (dim, blurred or marginal markers)
        second = cv2.aruco.DetectorParameters()
        for name in ("cornerRefinementMethod", "relativeCornerRefinmentWinSize", "cornerRefinementWinSize", "perspectiveRemovePixelPerCell",
                     "perspectiveRemoveIgnoredMarginPerCell"):
            setattr(second, name, getattr(parameters, name))
        second.adaptiveThreshConstant = 4
        second.minDistanceToBorder = 0
        second.polygonalApproxAccuracyRate = 0.03
        self._second_detector = cv2.aruco.ArucoDetector(aruco_dictionary(), second)
        self._expected = set(BOARD_MARKER_IDS) | {layout.cube_marker_id(c.name) for c in layout.puzzle.cubes}
        self._cv2 = cv2

    def detect(self, image: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The markers found: (id, 4 x 2 corners in px, undistorted with a calibration)."""
        cv2 = self._cv2
        if not isinstance(image, np.ndarray) or image.ndim not in (2, 3) or image.size == 0:
            raise PerceptionError(f"an image must be a non-empty 2-D (grey) or 3-D (BGR) array, got {getattr(image, 'shape', type(image))}")
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if grey.dtype != np.uint8:
            raise PerceptionError(f"an image must hold 8-bit pixels, got {grey.dtype}")
        corners, ids, _ = self._detector.detectMarkers(grey)
        found = []
        pairs = [] if ids is None else list(zip(ids.ravel().tolist(), corners))
        missing = self._expected - {m for m, _ in pairs}
        # three board markers are enough: a fourth one hidden is no reason to look again
        if missing - set(BOARD_MARKER_IDS) or len(set(BOARD_MARKER_IDS) - missing) < MIN_BOARD_MARKERS:
            more, more_ids, _ = self._second_detector.detectMarkers(grey)
            if more_ids is not None:
                pairs += [(m, c) for m, c in zip(more_ids.ravel().tolist(), more) if m in missing]
        for marker_id, c in pairs:
            pts = c.reshape(4, 2).astype(np.float64)
            if self.calibration is not None:
                k = self.calibration.camera_matrix
                pts = cv2.undistortPoints(pts.reshape(-1, 1, 2), k, self.calibration.dist_coeffs, P=k).reshape(4, 2)
            found.append((int(marker_id), pts))
        return found

    def perceive(self, image: np.ndarray) -> PuzzleState:
        """The puzzle's state in ``image`` (Supplementary Sec. 2: "the pose of the cubes ...
        allows us to compute the state of the puzzle")."""
        layout, puzzle = self.layout, self.layout.puzzle
        markers = self.detect(image)
        height, width = image.shape[:2]
        counts: dict[int, int] = {}
        for marker_id, _ in markers:
            counts[marker_id] = counts.get(marker_id, 0) + 1
        ambiguous: list[tuple[str, str]] = []
        board_pts, image_pts, seen_board = [], [], []
        for marker_id, pts in markers:
            if marker_id in BOARD_MARKER_IDS:
                if counts[marker_id] > 1:
                    continue
                board_pts.append(layout.board_marker_corners(marker_id))
                image_pts.append(pts)
                seen_board.append(marker_id)
        for marker_id in sorted(m for m in BOARD_MARKER_IDS if counts.get(m, 0) > 1):
            ambiguous.append((f"board marker {marker_id}", f"seen {counts[marker_id]} times"))
        all_cubes = tuple(c.name for c in puzzle.cubes)
        seen_board = sorted(seen_board)
        if len(seen_board) < MIN_BOARD_MARKERS:
            ambiguous.append(("board", f"{len(seen_board)} of the board markers 0-3 seen ({', '.join(map(str, seen_board)) or 'none'}); "
                                       f"at least {MIN_BOARD_MARKERS} are needed"))
            return PuzzleState(puzzle.id, unseen=all_cubes, ambiguous=tuple(ambiguous), board_markers=tuple(seen_board))
        cv2 = self._cv2
        src, dst = np.vstack(board_pts), np.vstack(image_pts)
        h0, _ = cv2.findHomography(src, dst, 0)
        if h0 is None:
            ambiguous.append(("board", "the board markers do not define a plane"))
            return PuzzleState(puzzle.id, unseen=all_cubes, ambiguous=tuple(ambiguous), board_markers=tuple(seen_board))
        projected = to_plane(h0, src)
        reprojection = float(np.sqrt(np.mean(np.sum((projected - dst) ** 2, axis=1))))
        if reprojection > MAX_BOARD_REPROJECTION_PX:
            ambiguous.append(("board", f"the board markers disagree by {reprojection:.1f} px (at most {MAX_BOARD_REPROJECTION_PX:g}): "
                                       "is the sheet flat, is it the right board?"))
            return PuzzleState(puzzle.id, unseen=all_cubes, ambiguous=tuple(ambiguous), board_markers=tuple(seen_board),
                               reprojection_px=reprojection)
        if self.calibration is not None:
            k = self.calibration.camera_matrix
        else:
            f = self.focal_px or focal_from_homography(h0, ((width - 1) / 2, (height - 1) / 2), src)
            if f is None:
                raise PerceptionError("the camera looks (nearly) square onto the board: its focal length cannot be estimated from "
                                      "the board markers; calibrate the camera (hrcopt robot calibrate) and give the calibration "
                                      "file (--calibration FILE), or tilt the camera by 10 degrees or more")
            k = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
        rotation, t = board_pose(h0, k)
        top_inv = np.linalg.inv(plane_homography(k, rotation, t, layout.cube_mm))
        camera = -(rotation.T @ t)  # the camera's centre in the board frame (mm)
        camera = (float(camera[0]), float(camera[1]), float(camera[2]) - layout.cube_mm)  # ... its height above the cubes' tops
        # ArUco's corners of a blurred marker lie inside it by about the same pixels for every
        # marker: the board markers, fitted by the homography, say by how much (each edge)
        inset_px = float(np.mean([side_px(to_plane(h0, corners_mm)) - side_px(pts) for corners_mm, pts in zip(board_pts, image_pts)])) / 2
        sightings, slots, off, seen_cubes = [], [], [], set()
        for marker_id, pts in markers:
            cube = layout.cube_for_marker(marker_id)
            if cube is None:
                continue
            seen_cubes.add(cube)
            if counts[marker_id] > 1:
                if all(w != f"cube {cube}" for w, _ in ambiguous):
                    ambiguous.append((f"cube {cube}", f"its marker {marker_id} is seen {counts[marker_id]} times"))
                continue
            x, y = to_plane(top_inv, marker_centre(pts)[None, :])[0]
            sighting = self._place(cube, marker_id, float(x), float(y), to_plane(top_inv, grown(pts, inset_px)), camera)
            sightings.append(sighting)
            if sighting.where == "slot":
                slots.append((sighting.slot, cube))
            elif sighting.where == "off_board":
                off.append(cube)
            else:
                ambiguous.append((f"cube {cube}", sighting.reason))
        taken: dict[str, list[str]] = {}
        for s, c in slots:
            taken.setdefault(s, []).append(c)
        for s, cs in taken.items():
            if len(cs) > 1:
                ambiguous.append((f"slot {s}", f"cubes {', '.join(cs)} are all within {layout.tolerance_mm:g} mm of it"))
        slots = [(s, c) for s, c in slots if len(taken[s]) == 1]
        return PuzzleState(
            puzzle.id, tuple(slots), tuple(off),
            tuple(c for c in all_cubes if c not in seen_cubes), tuple(ambiguous), tuple(seen_board), tuple(sightings),
            reprojection, float(k[0, 0]))

    def _place(self, cube: str, marker_id: int, x: float, y: float, corners_mm: np.ndarray, camera: tuple[float, float, float]) -> CubeSighting:
        """Where a cube's marker, centred at (x, y) on the cubes' top plane, puts the cube, seen
        from ``camera`` (its x, y and its height D above that plane, mm). A marker lying ``h``
        above that plane maps onto it ``D / (D - h)`` times its size, and ``D / (D - h)`` times
        as far from the camera's foot (similar triangles): its measured size gives its height,
        and a cube whose marker is not on the top plane (held, tilted, another board's) is in no
        slot. It is over the point at ``(D - h) / D`` of that distance: a cube held over the
        board, or over its edge, leaves the board unsure; one held (or measured above the
        plane) beyond the working area and its margin is off the board, held or not."""
        layout = self.layout
        sides = np.linalg.norm(corners_mm - np.roll(corners_mm, -1, axis=0), axis=1)
        side = float(sides.mean())
        height = camera[2] * (1.0 - layout.cube_marker_mm / side)
        if side < (1 - MARKER_SIZE_TOLERANCE) * layout.cube_marker_mm:
            return CubeSighting(cube, marker_id, x, y, "ambiguous", reason=self._off_plane(side, height))
        slot, distance = min(((s, math.dist((x, y), xy)) for s, xy in layout.slots.items()), key=lambda p: p[1])
        if height > HELD_MM:
            shrink = (camera[2] - height) / camera[2]
            over = (camera[0] + (x - camera[0]) * shrink, camera[1] + (y - camera[1]) * shrink)
            if not layout.on_working_area(*over, layout.margin_mm):
                return CubeSighting(cube, marker_id, over[0], over[1], "off_board", None,
                                    min(math.dist(over, xy) for xy in layout.slots.values()))
            return CubeSighting(cube, marker_id, over[0], over[1], "ambiguous", reason=self._off_plane(side, height))
        if distance <= layout.tolerance_mm:
            return CubeSighting(cube, marker_id, x, y, "slot", slot, distance)
        if distance <= layout.tolerance_mm + layout.margin_mm:
            return CubeSighting(cube, marker_id, x, y, "ambiguous", slot, distance,
                                f"{distance:.1f} mm from slot {slot}'s centre: in it within {layout.tolerance_mm:g} mm, "
                                f"out of it beyond {layout.tolerance_mm + layout.margin_mm:g} mm")
        if not layout.on_working_area(x, y, layout.margin_mm):
            return CubeSighting(cube, marker_id, x, y, "off_board", None, distance)
        return CubeSighting(cube, marker_id, x, y, "ambiguous", slot, distance,
                            f"on the board at ({x:.0f}, {y:.0f}) mm but in no slot" if layout.on_working_area(x, y)
                            else f"at the edge of the board at ({x:.0f}, {y:.0f}) mm")

    def _off_plane(self, side: float, height: float) -> str:
        """Why a marker measuring ``side`` mm on the cubes' top plane (``height`` mm off it) places its cube nowhere."""
        return (f"its marker measures {side:.1f} mm on the cubes' top plane, not {self.layout.cube_marker_mm:g} mm: "
                f"it lies {abs(height):.0f} mm {'above' if height > 0 else 'below'} the cubes' tops "
                "(held in a hand, not upright, or not of this board?)")


def calibrate_camera(images: Sequence[np.ndarray], layout: BoardLayout) -> CameraCalibration:
    """The camera's intrinsics from several views of the printed board (Zhang's planar method,
    ``cv2.calibrateCamera``) using the corners of the board markers: at least 3 images, each
    seeing all four board markers, from different tilts."""
    import cv2

    perceiver = Perceiver(layout)
    object_points, image_points, size = [], [], None
    for k, image in enumerate(images):
        found = {m: pts for m, pts in perceiver.detect(image) if m in BOARD_MARKER_IDS}
        if len(found) < len(BOARD_MARKER_IDS):
            continue
        h, w = image.shape[:2]
        if size is not None and size != (w, h):
            raise PerceptionError(f"calibration images must have one size; image {k} is {w} x {h}, the first {size[0]} x {size[1]}")
        size = (w, h)
        obj = np.vstack([np.column_stack([layout.board_marker_corners(m), np.zeros(4)]) for m in BOARD_MARKER_IDS])
        object_points.append(obj.astype(np.float32))
        image_points.append(np.vstack([found[m] for m in BOARD_MARKER_IDS]).astype(np.float32))
    if len(object_points) < 3 or size is None:
        raise PerceptionError(f"calibration needs at least 3 images that each show the 4 board markers; {len(object_points)} of "
                              f"{len(images)} do")
    flags = cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    rms, k, dist, _, _ = cv2.calibrateCamera(object_points, image_points, size, None, None, flags=flags)
    return CameraCalibration(k, dist.ravel(), size, float(rms))


"""A synthetic camera: it renders the printed board and the cubes of a given state from a camera
pose, with the ground truth beside each image (``hrcopt board render``, the perception
benchmark, the robot's tests).

The synthetic camera is a pinhole camera (focal length ``focal_px``, principal point at the
image centre) that renders at twice its resolution and averages down (each pixel integrates
its area), then applies what a real camera adds (:class:`Noise`): uneven light (a gradient, a
vignette, a soft shadow), lens blur, sensor noise (read noise and shot noise) and, optionally,
an occluding arm. It never guesses what it hides: the ground truth (:class:`SceneTruth`) lists
the markers that are not fully in view, and perception must report those cubes unseen.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from hrcopt.robot.board import BOARD_MARKER_IDS, BoardLayout, marker_image, square_corners
from hrcopt.robot.camera import CameraError
from hrcopt.robot.perception import PuzzleState
from hrcopt.study.puzzles import PuzzleBoard

#: texture resolution of the sheet and the stickers (px per mm); 6 makes every marker module whole
TEXTURE_PPM = 6
SUPERSAMPLE = 2


@dataclass(frozen=True)
class CameraPose:
    """A camera looking at ``target_mm`` from ``position_mm`` (board frame), rolled by
    ``roll_deg`` about its optical axis; ``up`` is the board direction the top of the image
    points to when the camera looks straight down."""

    position_mm: tuple[float, float, float]
    target_mm: tuple[float, float, float]
    roll_deg: float = 0.0
    up: tuple[float, float] = (0.0, 1.0)

    def rotation_translation(self) -> tuple[np.ndarray, np.ndarray]:
        """R (board to camera: rows are the camera's x right, y down, z forward) and t."""
        c, target = np.asarray(self.position_mm, float), np.asarray(self.target_mm, float)
        z = target - c
        z /= np.linalg.norm(z)
        u = target - c
        u[2] = 0.0
        if np.linalg.norm(u) < 1e-6 * np.linalg.norm(target - c):
            u = np.array([self.up[0], self.up[1], 0.0])
        u /= np.linalg.norm(u)
        y = -(u - (u @ z) * z)
        if np.linalg.norm(y) < 1e-9:
            raise CameraError(f"the camera pose {self} leaves the image's up direction undefined")
        y /= np.linalg.norm(y)
        x = np.cross(y, z)
        r = np.vstack([x, y, z])
        a = math.radians(self.roll_deg)
        roll = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
        r = roll @ r
        return r, -r @ c

    @classmethod
    def looking_at(cls, target: tuple[float, float], distance_mm: float, tilt_deg: float, azimuth_deg: float,
                   roll_deg: float = 0.0) -> CameraPose:
        """A camera ``distance_mm`` from ``target`` (on the sheet), ``tilt_deg`` from the
        vertical, on the side ``azimuth_deg`` (0: towards +x) of the target."""
        t, a = math.radians(tilt_deg), math.radians(azimuth_deg)
        position = (target[0] + distance_mm * math.sin(t) * math.cos(a), target[1] + distance_mm * math.sin(t) * math.sin(a),
                    distance_mm * math.cos(t))
        return cls(position, (target[0], target[1], 0.0), roll_deg, (-math.cos(a), -math.sin(a)))


@dataclass(frozen=True)
class Noise:
    """What a real camera adds: ``gain`` (exposure), ``gradient`` (light falling across the
    image, a share), ``vignette`` (darker corners, a share), ``shadow`` (a soft dark patch, a
    share), ``blur_px`` (Gaussian sigma of the lens blur), ``read_noise`` and ``shot_noise``
    (grey levels), ``occlusion`` (an arm across the image)."""

    gain: float = 1.0
    gradient: float = 0.0
    gradient_angle_deg: float = 0.0
    vignette: float = 0.0
    shadow: float = 0.0
    blur_px: float = 0.0
    read_noise: float = 0.0
    shot_noise: float = 0.0
    occlusion: bool = False

    @classmethod
    def realistic(cls, rng: np.random.Generator) -> Noise:
        """A random condition of a lab (the ranges of the perception benchmark)."""
        return cls(gain=float(rng.uniform(0.5, 1.15)), gradient=float(rng.uniform(0.0, 0.5)),
                   gradient_angle_deg=float(rng.uniform(0, 360)), vignette=float(rng.uniform(0.0, 0.35)),
                   shadow=float(rng.uniform(0.0, 0.45)), blur_px=float(rng.uniform(0.3, 1.3)),
                   read_noise=float(rng.uniform(1.0, 5.0)), shot_noise=float(rng.uniform(0.1, 0.5)),
                   occlusion=bool(rng.random() < 0.3))


NO_NOISE = Noise()


@dataclass(frozen=True)
class CubePlacement:
    """Where a cube stands: its centre on the sheet (mm), its rotation about z, and how high
    above the sheet a hand holds it (``z_mm``; 0: it stands on the sheet)."""

    x_mm: float
    y_mm: float
    yaw_deg: float = 0.0
    z_mm: float = 0.0


@dataclass(frozen=True)
class SceneTruth:
    """What the image shows: the exact state (cubes whose marker is not fully in view are
    listed unseen), the board markers fully in view, and where each cube stands."""

    state: PuzzleState
    placements: Mapping[str, CubePlacement] = field(default_factory=dict)
    hidden: tuple[str, ...] = ()
    board_markers_visible: tuple[int, ...] = BOARD_MARKER_IDS


def hex_bgr(colour: str) -> tuple[float, float, float]:
    c = colour.lstrip("#")
    try:
        r, g, b = (int(c[i:i + 2], 16) for i in (0, 2, 4))
    except ValueError:
        r = g = b = 136
    return float(b), float(g), float(r)


# -- textures --------------------------------------------------------------------------------
def sheet_texture(layout: BoardLayout) -> tuple[np.ndarray, np.ndarray]:
    """The printed sheet as a BGR image at :data:`TEXTURE_PPM` pixels per mm (the working area's
    outline, the board markers, each slot's square and name, a margin of white around), and the
    3 x 3 map from its pixels to the board frame (mm)."""
    import cv2

    lay, ppm = layout, TEXTURE_PPM
    margin = lay.board_marker_mm / 2 + 10.0
    x0, y1 = -margin, lay.height_mm + margin
    w = int(round((lay.width_mm + 2 * margin) * ppm))
    h = int(round((lay.height_mm + 2 * margin) * ppm))
    sheet = np.full((h, w, 3), 236, np.uint8)

    def px(x: float, y: float) -> tuple[int, int]:
        return int(round((x - x0) * ppm)), int(round((y1 - y) * ppm))

    cv2.rectangle(sheet, px(0, lay.height_mm), px(lay.width_mm, 0), (150, 150, 150), 2)
    for marker_id, (cx, cy) in zip(BOARD_MARKER_IDS, lay.board_marker_centres):
        side = int(round(lay.board_marker_mm * ppm))
        img = marker_image(marker_id, side // 6)
        c0, r0 = px(cx - lay.board_marker_mm / 2, cy + lay.board_marker_mm / 2)
        sheet[r0:r0 + side, c0:c0 + side] = img[:, :, None]
    for slot, (x, y) in lay.slots.items():
        half = lay.cube_mm / 2
        cv2.rectangle(sheet, px(x - half, y + half), px(x + half, y - half), (90, 90, 90), 2)
        cv2.putText(sheet, slot, px(x - half + 2, y + half - 9), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (60, 60, 60), 3)
    texture_to_board = np.array([[1 / ppm, 0, x0 + 0.5 / ppm], [0, -1 / ppm, y1 - 0.5 / ppm], [0, 0, 1.0]])
    return sheet, texture_to_board


def sticker_texture(layout: BoardLayout, marker_id: int) -> np.ndarray:
    """A cube's top face as a BGR image at :data:`TEXTURE_PPM` pixels per mm: its marker
    centred on white, the top of the marker up."""
    ppm = TEXTURE_PPM
    size = int(round(layout.cube_mm * ppm))
    side = int(round(layout.cube_marker_mm * ppm))
    sticker = np.full((size, size, 3), 242, np.uint8)
    o = (size - side) // 2
    sticker[o:o + side, o:o + side] = marker_image(marker_id, side // 6)[:, :, None]
    return sticker


def beside_board(layout: BoardLayout, count: int) -> list[tuple[float, float]]:
    """Where ``count`` free cubes stand (their centres, mm): in a row in front of the sheet (and,
    if they do not fit, behind it), clear of the board markers."""
    lay = layout
    pitch = lay.cube_mm + 16.0
    per_row = max(1, int(lay.width_mm // pitch))
    front = -(lay.board_marker_mm / 2 + lay.margin_mm + lay.cube_mm / 2 + 12.0)
    rows = (front, lay.height_mm - front)
    x_start = (lay.width_mm - (min(count, per_row) - 1) * pitch) / 2
    places = []
    for k in range(count):
        row, col = divmod(k, per_row)
        if row >= len(rows):
            raise CameraError(f"{count} free cubes do not fit beside the board")
        places.append((x_start + col * pitch, rows[row]))
    return places


class SyntheticCamera:
    """Renders ``layout``'s board and cubes as a ``width`` x ``height`` camera with focal length
    ``focal_px`` would see them (the default is Nao's top camera at 640 x 480: about 61 degrees
    across)."""

    def __init__(self, layout: BoardLayout, width: int = 640, height: int = 480, focal_px: float = 545.0) -> None:
        if width < 16 or height < 16 or not focal_px > 0:
            raise CameraError(f"a synthetic camera needs width, height >= 16 px and focal_px > 0, got {width}, {height}, {focal_px}")
        self.layout, self.width, self.height, self.focal_px = layout, int(width), int(height), float(focal_px)
        self._sheet, self._sheet_from_texture = sheet_texture(layout)
        self._stickers = {c.name: sticker_texture(layout, layout.cube_marker_id(c.name)) for c in layout.puzzle.cubes}

    @property
    def camera_matrix(self) -> np.ndarray:
        return np.array([[self.focal_px, 0, (self.width - 1) / 2], [0, self.focal_px, (self.height - 1) / 2], [0, 0, 1.0]])

    # -- geometry --------------------------------------------------------------------------------
    def _k(self, scale: int) -> np.ndarray:
        k = self.camera_matrix.copy()
        k[0, 0] *= scale
        k[1, 1] *= scale
        k[0, 2] = k[0, 2] * scale + (scale - 1) / 2
        k[1, 2] = k[1, 2] * scale + (scale - 1) / 2
        return k

    def project(self, pose: CameraPose, points_mm: np.ndarray, scale: int = 1) -> np.ndarray:
        """Board-frame points (N x 3, mm) to pixels (N x 2); points behind the camera raise."""
        r, t = pose.rotation_translation()
        cam = np.asarray(points_mm, float) @ r.T + t
        if np.any(cam[:, 2] <= 1.0):
            raise CameraError("part of the scene is behind the camera")
        p = cam @ self._k(scale).T
        return p[:, :2] / p[:, 2:3]

    def cube_corners(self, placement: CubePlacement) -> np.ndarray:
        """The 8 corners (mm) of a cube: 4 at its bottom (on the sheet, or held ``z_mm`` above
        it), then 4 on its top face."""
        half, a = self.layout.cube_mm / 2, math.radians(placement.yaw_deg)
        c, s = math.cos(a), math.sin(a)
        local = [(-half, -half), (half, -half), (half, half), (-half, half)]
        base = [(placement.x_mm + c * u - s * v, placement.y_mm + s * u + c * v) for u, v in local]
        z = placement.z_mm
        return np.array([(x, y, z) for x, y in base] + [(x, y, z + self.layout.cube_mm) for x, y in base])

    def marker_polygon(self, pose: CameraPose, placement: CubePlacement, scale: int = 1) -> np.ndarray:
        a = math.radians(placement.yaw_deg)
        corners = square_corners(0.0, 0.0, self.layout.cube_marker_mm)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        xy = corners @ rot.T + (placement.x_mm, placement.y_mm)
        return self.project(pose, np.column_stack([xy, np.full(4, placement.z_mm + self.layout.cube_mm)]), scale)

    def board_marker_polygon(self, pose: CameraPose, marker_id: int, scale: int = 1) -> np.ndarray:
        xy = self.layout.board_marker_corners(marker_id)
        return self.project(pose, np.column_stack([xy, np.zeros(4)]), scale)

    def _silhouettes(self, pose: CameraPose, placements: Mapping[str, CubePlacement]) -> list[np.ndarray]:
        import cv2

        return [cv2.convexHull(self.project(pose, self.cube_corners(p)).astype(np.float32)) for p in placements.values()]

    def _unblocked(self, pose: CameraPose, placements: Mapping[str, CubePlacement], occluder: np.ndarray | None = None) -> list[int]:
        """The board markers fully in the frame that no cube (and not ``occluder``) covers."""
        import cv2

        shapes = self._silhouettes(pose, placements) + ([] if occluder is None else [occluder])
        visible = []
        for marker_id in BOARD_MARKER_IDS:
            poly = self.board_marker_polygon(pose, marker_id)
            inside = bool(np.all(poly >= 2) and np.all(poly[:, 0] <= self.width - 3) and np.all(poly[:, 1] <= self.height - 3))
            if inside and not any(cv2.intersectConvexConvex(s, poly.astype(np.float32))[0] > 0 for s in shapes):
                visible.append(marker_id)
        return visible

    # -- rendering -------------------------------------------------------------------------------
    def render(self, placements: Mapping[str, CubePlacement], pose: CameraPose, noise: Noise = NO_NOISE,
               rng: np.random.Generator | None = None, state: PuzzleState | None = None, hand: np.ndarray | None = None,
               sensor_rng: np.random.Generator | None = None) -> tuple[np.ndarray, SceneTruth]:
        """The BGR image of the cubes at ``placements`` seen from ``pose``, and its truth.
        ``state`` is the state the placements stand for (the truth's; cubes whose marker is not
        fully in view become unseen); without it the truth is worked out from the placements.
        ``hand``: a hand and its arm over the board (a polygon, px), drawn over the sheet and the
        cubes standing on it and under a cube held above it (the hand holds it by its sides).
        ``sensor_rng``: where the sensor noise is drawn from (default ``rng``): the frames of a
        still scene are one scene (``rng`` seeded alike) with fresh sensor noise each."""
        import cv2

        rng = rng if rng is not None else np.random.default_rng(0)
        s = SUPERSAMPLE
        w, h = self.width * s, self.height * s
        r, t = pose.rotation_translation()
        k = self._k(s)
        image = np.empty((h, w, 3), np.float32)
        image[:] = (92, 104, 118)  # the table
        table = rng.normal(0.0, 6.0, (h // 16 + 1, w // 16 + 1, 1)).astype(np.float32)
        image += cv2.resize(table, (w, h), interpolation=cv2.INTER_CUBIC)[:, :, None]
        sheet_h = k @ np.column_stack([r[:, 0], r[:, 1], t]) @ self._sheet_from_texture
        self._check_in_front(pose)
        cv2.warpPerspective(self._sheet.astype(np.float32), sheet_h, (w, h), dst=image, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_TRANSPARENT)
        camera_position = -r.T @ t
        order = sorted(placements, key=lambda c: -math.dist(camera_position[:2], (placements[c].x_mm, placements[c].y_mm)))
        for cube in (c for c in order if placements[c].z_mm == 0):
            self._draw_cube(image, cube, placements[cube], pose, camera_position, k, r, t)
        if hand is not None:
            cv2.fillPoly(image, [np.round(np.asarray(hand) * s).astype(np.int32)], (110, 140, 195), cv2.LINE_AA)
        for cube in (c for c in order if placements[c].z_mm != 0):
            self._draw_cube(image, cube, placements[cube], pose, camera_position, k, r, t)
        occluder = self._occluder(placements, pose, rng) if noise.occlusion else None
        if occluder is not None:
            shade = float(rng.uniform(0.75, 1.0))
            cv2.fillPoly(image, [np.round(occluder * s).astype(np.int32)], (120 * shade, 150 * shade, 205 * shade), cv2.LINE_AA)
        small = cv2.resize(image, (self.width, self.height), interpolation=cv2.INTER_AREA)
        small = self._apply_noise(small, noise, rng, rng if sensor_rng is None else sensor_rng)
        truth = self._truth(placements, pose, occluder, state, None if hand is None else np.asarray(hand, np.float32))
        return small, truth

    def still_frames(self, placements: Mapping[str, CubePlacement], pose: CameraPose, noise: Noise, rng: np.random.Generator,
                     frames: int, state: PuzzleState | None = None) -> tuple[list[np.ndarray], SceneTruth]:
        """``frames`` consecutive frames of a still scene (the board as the camera sees it
        while nobody touches it): one scene, drawn from ``rng``, each frame with fresh sensor
        noise; and its truth."""
        seed = int(rng.integers(2 ** 63))
        images, truth = [], None
        for _ in range(frames):
            image, truth = self.render(placements, pose, noise, np.random.default_rng(seed), state, sensor_rng=rng)
            images.append(image)
        if truth is None:
            raise CameraError(f"a still scene needs at least one frame, got {frames}")
        return images, truth

    def _check_in_front(self, pose: CameraPose) -> None:
        lay = self.layout
        corners = np.array([[0, 0, 0], [lay.width_mm, 0, 0], [lay.width_mm, lay.height_mm, 0], [0, lay.height_mm, 0]], float)
        self.project(pose, corners)

    def _draw_cube(self, image, cube, placement, pose, camera_position, k, r, t) -> None:
        import cv2

        lay, s = self.layout, SUPERSAMPLE
        corners = self.cube_corners(placement)
        colour = np.array(hex_bgr(lay.puzzle.cube(cube).colour))
        light = np.array([0.4, -0.5, 0.77])
        light /= np.linalg.norm(light)
        px = self.project(pose, corners, s)
        for i in range(4):
            j = (i + 1) % 4
            a, b = corners[i], corners[j]
            normal = np.cross(b - a, [0.0, 0.0, 1.0])
            normal /= np.linalg.norm(normal)
            centre = (a + b) / 2 + [0, 0, lay.cube_mm / 2]  # a and b are at the cube's bottom
            if normal @ (camera_position - centre) <= 0:
                continue
            shade = 0.45 + 0.45 * max(0.0, float(normal @ light))
            face = np.round(px[[i, j, j + 4, i + 4]]).astype(np.int32)
            cv2.fillConvexPoly(image, face, tuple(float(v) for v in colour * shade), cv2.LINE_AA)
        # the top face: the sticker, warped onto the plane z = cube_mm
        ppm, a = TEXTURE_PPM, math.radians(placement.yaw_deg)
        half = lay.cube_mm / 2
        local = np.array([[1 / ppm, 0, -half + 0.5 / ppm], [0, -1 / ppm, half - 0.5 / ppm], [0, 0, 1.0]])
        place = np.array([[math.cos(a), -math.sin(a), placement.x_mm], [math.sin(a), math.cos(a), placement.y_mm], [0, 0, 1.0]])
        top = k @ np.column_stack([r[:, 0], r[:, 1], (placement.z_mm + lay.cube_mm) * r[:, 2] + t]) @ place @ local
        quad = px[4:]
        x0, y0 = np.floor(quad.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(quad.max(axis=0)).astype(int) + 2
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, image.shape[1]), min(y1, image.shape[0])
        if x1 <= x0 or y1 <= y0:
            return
        shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1.0]]) @ top
        sticker = self._stickers[cube].astype(np.float32)
        patch = cv2.warpPerspective(sticker, shift, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(np.ones(sticker.shape[:2], np.float32), shift, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR)
        roi = image[y0:y1, x0:x1]
        roi[:] = roi * (1 - mask[:, :, None]) + patch * mask[:, :, None]

    def _occluder(self, placements: Mapping[str, CubePlacement], pose: CameraPose, rng: np.random.Generator) -> np.ndarray | None:
        """An arm reaching in from an edge of the image (a polygon in px) that covers at most one
        board marker and no cube's marker; None when 20 tries find none."""
        import cv2

        keep = [self.marker_polygon(pose, p).astype(np.float32) for p in placements.values()]
        boards = [self.board_marker_polygon(pose, m).astype(np.float32) for m in BOARD_MARKER_IDS]
        w, h = self.width, self.height
        for _ in range(20):
            edge = rng.integers(4)
            u = rng.uniform(0.1, 0.9)
            start = [(u * w, -20), (w + 20, u * h), (u * w, h + 20), (-20, u * h)][edge]
            inward = np.array([(0, 1), (-1, 0), (0, -1), (1, 0)][edge], float)
            angle = rng.uniform(-0.6, 0.6)
            direction = np.array([inward[0] * math.cos(angle) - inward[1] * math.sin(angle),
                                  inward[0] * math.sin(angle) + inward[1] * math.cos(angle)])
            length, width = rng.uniform(0.15, 0.45) * max(w, h), rng.uniform(0.07, 0.16) * max(w, h)
            arm = arm_polygon(np.asarray(start, float), np.asarray(start) + direction * length, width)
            if any(cv2.intersectConvexConvex(arm, m)[0] > 0 for m in keep):
                continue
            if sum(cv2.intersectConvexConvex(arm, b)[0] > 0 for b in boards) > 1:
                continue
            if len(self._unblocked(pose, placements, arm)) < 3:
                continue
            return arm
        return None

    def _apply_noise(self, image: np.ndarray, noise: Noise, rng: np.random.Generator, sensor_rng: np.random.Generator) -> np.ndarray:
        import cv2

        h, w = image.shape[:2]
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        xn, yn = (xx - w / 2) / (w / 2), (yy - h / 2) / (h / 2)
        a = math.radians(noise.gradient_angle_deg)
        light = noise.gain * (1 + noise.gradient * 0.5 * (xn * math.cos(a) + yn * math.sin(a)))
        light = light * (1 - noise.vignette * 0.5 * (xn ** 2 + yn ** 2))
        if noise.shadow > 0:
            cx, cy = rng.uniform(-0.8, 0.8, 2)
            sx, sy = rng.uniform(0.2, 0.6, 2)
            light = light * (1 - noise.shadow * np.exp(-(((xn - cx) / sx) ** 2 + ((yn - cy) / sy) ** 2)))
        out = image * light[:, :, None]
        if noise.blur_px > 0:
            out = cv2.GaussianBlur(out, (0, 0), noise.blur_px)
        if noise.read_noise > 0 or noise.shot_noise > 0:
            sigma = np.sqrt(noise.read_noise ** 2 + noise.shot_noise ** 2 * np.clip(out, 0, 255))
            out = out + sensor_rng.standard_normal(out.shape).astype(np.float32) * sigma
        return np.clip(np.round(out), 0, 255).astype(np.uint8)

    def _truth(self, placements, pose, occluder, state: PuzzleState | None, hand: np.ndarray | None = None) -> SceneTruth:
        import cv2

        def in_frame(poly: np.ndarray) -> bool:
            return bool(np.all(poly >= 2) and np.all(poly[:, 0] <= self.width - 3) and np.all(poly[:, 1] <= self.height - 3))

        def covered(poly: np.ndarray, by: np.ndarray | None) -> bool:
            return by is not None and cv2.intersectConvexConvex(by, poly.astype(np.float32))[0] > 0

        hand = None if hand is None else cv2.convexHull(hand)  # a hand's outline need not be convex: its hull covers it

        hidden = tuple(c.name for c in self.layout.puzzle.cubes if c.name in placements
                       and (not in_frame(m := self.marker_polygon(pose, placements[c.name])) or covered(m, occluder)
                            or (placements[c.name].z_mm == 0 and covered(m, hand))))
        visible = [m for m in self._unblocked(pose, placements, occluder) if not covered(self.board_marker_polygon(pose, m), hand)]
        if state is None:
            state = self.state_of(placements)
        missing = [c.name for c in self.layout.puzzle.cubes if c.name not in placements]
        unseen = tuple(c for c in (c.name for c in self.layout.puzzle.cubes) if c in hidden or c in missing)
        truth_state = replace(state, slots=tuple(p for p in state.slots if p[1] not in unseen),
                              off_board=tuple(c for c in state.off_board if c not in unseen), unseen=unseen,
                              board_markers=tuple(visible))
        return SceneTruth(truth_state, dict(placements), hidden, tuple(visible))

    def state_of(self, placements: Mapping[str, CubePlacement]) -> PuzzleState:
        """The state placements stand for, by the board's rules (a cube within tolerance of a
        slot is in it; one outside the working area is off the board, held or not; else
        ambiguous, as is a cube held over the board)."""
        lay = self.layout
        slots, off, ambiguous = [], [], []
        for c in lay.puzzle.cubes:
            if c.name not in placements:
                continue
            p = placements[c.name]
            slot, d = min(((s, math.dist((p.x_mm, p.y_mm), xy)) for s, xy in lay.slots.items()), key=lambda q: q[1])
            if d > lay.tolerance_mm + lay.margin_mm and not lay.on_working_area(p.x_mm, p.y_mm, lay.margin_mm):
                off.append(c.name)
            elif p.z_mm != 0:
                ambiguous.append((f"cube {c.name}", f"held {p.z_mm:g} mm above the sheet"))
            elif d <= lay.tolerance_mm:
                slots.append((slot, c.name))
            else:
                ambiguous.append((f"cube {c.name}", "placed where the robot must be unsure"))
        return PuzzleState(lay.puzzle.id, tuple(slots), tuple(off), (), tuple(ambiguous))

    # -- scenes ------------------------------------------------------------------------------------
    def placements_for(self, board: PuzzleBoard | Mapping[str, str], rng: np.random.Generator | None = None,
                       jitter_mm: float | None = None, yaw_jitter_deg: float = 12.0) -> dict[str, CubePlacement]:
        """Where the cubes stand for a board (slot -> cube): the placed ones within ``jitter_mm``
        (default: tolerance_mm - 4) of their slot, the free ones in a row in front of the sheet
        (and, if they do not fit, behind it), clear of the board markers."""
        lay = self.layout
        rng = rng if rng is not None else np.random.default_rng(0)
        by_slot = board.by_slot if isinstance(board, PuzzleBoard) else dict(board)
        jitter = lay.tolerance_mm - 4.0 if jitter_mm is None else jitter_mm
        placements: dict[str, CubePlacement] = {}
        for slot, cube in by_slot.items():
            x, y = lay.slots[slot]
            r, a = jitter * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
            placements[cube] = CubePlacement(x + r * math.cos(a), y + r * math.sin(a), float(rng.uniform(-yaw_jitter_deg, yaw_jitter_deg)))
        free = [c.name for c in lay.puzzle.cubes if c.name not in placements]
        for cube, (x, y) in zip(free, beside_board(lay, len(free))):
            placements[cube] = CubePlacement(x + rng.uniform(-3, 3), y + rng.uniform(-3, 3), float(rng.uniform(0, 360)))
        return placements

    def random_pose(self, rng: np.random.Generator, placements: Mapping[str, CubePlacement], tilt_max_deg: float = 40.0,
                    distance_mm: tuple[float, float] = (420.0, 650.0), tries: int = 200, tilt_min_deg: float = 8.0) -> CameraPose:
        """A random camera pose (any side, tilted ``tilt_min_deg`` to ``tilt_max_deg`` from the
        vertical, rolled up to 10 degrees) that sees every cube's
        marker and at least three board markers. The default least tilt is a camera at an angle to
        the table, as the robot's head looks at it; a view square onto the board needs a
        calibration (:func:`hrcopt.robot.perception.focal_from_homography`)."""
        lay = self.layout
        centre = (lay.width_mm / 2, lay.height_mm / 2)
        for _ in range(tries):
            pose = CameraPose.looking_at((centre[0] + rng.uniform(-30, 30), centre[1] + rng.uniform(-30, 30)),
                                         float(rng.uniform(*distance_mm)), float(math.sqrt(tilt_min_deg ** 2 + (tilt_max_deg ** 2 - tilt_min_deg ** 2) * rng.random())),
                                         float(rng.uniform(0, 360)), float(rng.uniform(-10, 10)))
            try:
                polys = [self.marker_polygon(pose, p) for p in placements.values()]
                boards = [self.board_marker_polygon(pose, m) for m in BOARD_MARKER_IDS]
            except CameraError:
                continue
            inside = [bool(np.all(p >= 4) and np.all(p[:, 0] <= self.width - 5) and np.all(p[:, 1] <= self.height - 5))
                      for p in (*polys, *boards)]
            if all(inside[:len(polys)]) and sum(inside[len(polys):]) >= 3 and len(self._unblocked(pose, placements)) >= 3:
                return pose
        raise CameraError(f"no camera pose in {tries} tries sees every cube and three board markers")


def arm_polygon(start_px: np.ndarray, tip_px: np.ndarray, width_px: float) -> np.ndarray:
    """An arm ``width_px`` wide from ``start_px`` (where it enters the image) to its hand at
    ``tip_px``: a polygon in px."""
    direction = (tip_px - start_px) / max(float(np.linalg.norm(tip_px - start_px)), 1e-9)
    normal = np.array([-direction[1], direction[0]]) * width_px / 2
    return np.array([start_px + normal, tip_px + normal * 0.8, tip_px + direction * width_px * 0.4, tip_px - normal * 0.8,
                     start_px - normal], np.float32)


@dataclass(frozen=True)
class HandMove:
    """A person's hand moving over the board: through ``waypoints`` (x, y, z mm in the board
    frame) in order at ``speed_mm_s``, pausing ``hovers_s[i]`` at waypoint i; a cube it
    carries is let go at waypoint ``release`` (set down there, on the sheet), and after the
    last waypoint the hand has left the camera's view."""

    waypoints: tuple[tuple[float, float, float], ...]
    speed_mm_s: float
    hovers_s: tuple[float, ...]
    release: int | None = None

    def __post_init__(self) -> None:
        if len(self.waypoints) < 2 or len(self.hovers_s) != len(self.waypoints) or not self.speed_mm_s > 0:
            raise CameraError(f"a hand's move needs two or more waypoints, a pause at each and a positive speed, got "
                              f"{len(self.waypoints)} waypoints, {len(self.hovers_s)} pauses, {self.speed_mm_s} mm/s")

    def arrivals_s(self) -> list[float]:
        """When the hand reaches each waypoint."""
        times, t = [0.0], 0.0
        for k in range(1, len(self.waypoints)):
            t += self.hovers_s[k - 1] + math.dist(self.waypoints[k - 1], self.waypoints[k]) / self.speed_mm_s
            times.append(t)
        return times

    @property
    def duration_s(self) -> float:
        return self.arrivals_s()[-1] + self.hovers_s[-1]

    def at(self, t_s: float) -> tuple[np.ndarray, bool]:
        """Where the hand is at ``t_s`` (mm), and whether it has let its cube go."""
        arrivals = self.arrivals_s()
        released = self.release is not None and t_s >= arrivals[self.release]
        for k in range(len(self.waypoints) - 1):
            leave = arrivals[k] + self.hovers_s[k]
            if t_s <= leave:
                return np.asarray(self.waypoints[k], float), released
            if t_s < arrivals[k + 1]:
                a, b = np.asarray(self.waypoints[k], float), np.asarray(self.waypoints[k + 1], float)
                return a + (b - a) * (t_s - leave) / (arrivals[k + 1] - leave), released
        return np.asarray(self.waypoints[-1], float), released


def moving_hand_frames(camera: SyntheticCamera, placements: Mapping[str, CubePlacement], pose: CameraPose, noise: Noise,
                       rng: np.random.Generator, move: HandMove, *, carried: str | None = None, frame_s: float = 0.5,
                       still_frames: int = 3) -> tuple[list[np.ndarray], list[SceneTruth]]:
    """Frames ``frame_s`` apart (from a random moment) while a hand moves along ``move`` over
    the scene, carrying the cube ``carried`` (its bottom at the hand's height, the hand
    holding it by its sides) until it lets it go; then ``still_frames`` frames with the hand
    gone. One scene (light, table) for all, fresh sensor noise in each; each frame's truth
    (a cube carried over the board is ambiguous, one carried beside it off the board)."""
    seed = int(rng.integers(2 ** 63))
    start = np.array([rng.uniform(0.2, 0.8) * camera.width, camera.height + 30.0])  # the arm enters at the image's bottom
    width = float(rng.uniform(0.08, 0.14)) * max(camera.width, camera.height)
    times = np.arange(float(rng.uniform(0, frame_s)), move.duration_s, frame_s).tolist()
    times += [move.duration_s + frame_s * (k + 1) for k in range(still_frames)]
    images, truths = [], []
    scene = dict(placements)
    for t in times:
        point, released = move.at(t)
        hand = None
        if t <= move.duration_s:
            tip = point + (0.0, 0.0, camera.layout.cube_mm / 2 if carried is not None else 0.0)
            hand = arm_polygon(start, camera.project(pose, tip[None, :])[0], width)
        if carried is not None:
            yaw = scene[carried].yaw_deg
            x, y, z = move.waypoints[move.release] if released and move.release is not None else point
            scene[carried] = CubePlacement(float(x), float(y), yaw, 0.0 if released else float(z))
        image, truth = camera.render(scene, pose, noise, np.random.default_rng(seed), None, hand, sensor_rng=rng)
        images.append(image)
        truths.append(truth)
    return images, truths


def render_state(camera: SyntheticCamera, board: PuzzleBoard, pose: CameraPose, noise: Noise = NO_NOISE,
                 rng: np.random.Generator | None = None) -> tuple[np.ndarray, SceneTruth]:
    """The image of a concrete board (placed cubes in their slots, the others beside the
    sheet) and its truth."""
    rng = rng if rng is not None else np.random.default_rng(0)
    placements = camera.placements_for(board, rng)
    return camera.render(placements, pose, noise, rng, PuzzleState.of_board(board))


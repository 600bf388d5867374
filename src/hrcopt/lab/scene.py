"""The lab's scene in MJCF (MuJoCo's model format), built from a puzzle's board file
(:mod:`hrcopt.robot.board`): the table, the printed sheet with its board markers as a texture
(the sheet ``hrcopt board print`` draws: DICT_4X4_50, the same geometry), one free cube of
``cube_mm`` per cube of the puzzle with its marker sticker on its top face, standing in a row in
front of the sheet, and two cameras:

* ``robot``: where the paper's robot looks from (Sec. 5.3.1: Nao across the table from the
  participant, its top camera, 640 x 480 px, about 61 degrees across, tilted down at the board);
* ``overhead``: a fixed camera straight above the board (a view square onto the board, whose
  focal length only a calibration gives).

:func:`write_scene` writes the folder ``scene.xml``, its textures, and for each camera its
calibration file (``robot.calibration.json``: the camera matrix of a pinhole camera with
MuJoCo's vertical field of view, no distortion; :class:`hrcopt.robot.perception.CameraCalibration`),
the file the perceiver reads (``--calibration``). The world frame is the board frame in metres:
x from board marker 0 to marker 1, y towards marker 3, z up from the table's top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.files import whole_folder
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.perception import CameraCalibration
from hrcopt.robot.synthetic import TEXTURE_PPM, CameraPose, beside_board, hex_bgr, sheet_texture, sticker_texture

SCENE_FILE = "scene.xml"
#: the name of the custom text in the scene that says which puzzle its board is
PUZZLE_TEXT = "hrcopt.puzzle"
#: the cameras' image size (px) and focal length (px): Nao's top camera at 640 x 480
IMAGE_SIZE = (640, 480)
FOCAL_PX = 545.0
#: the mass of a cube (kg): a 40 mm wooden cube
CUBE_KG = 0.04
#: the table's top (mm beyond the sheet on each side) and its thickness
TABLE_BORDER_MM, TABLE_MM = 250.0, 30.0


class SceneError(HrcoptError):
    """A scene that cannot be written or read (not a scene of hrcopt, another puzzle's...)."""


@dataclass(frozen=True)
class SceneCamera:
    """A camera of the scene: its name and its pose in the board frame (mm)."""

    name: str
    pose: CameraPose

    def calibration(self) -> CameraCalibration:
        """The intrinsics of MuJoCo's pinhole camera: focal length :data:`FOCAL_PX` in both
        directions (MuJoCo's ``fovy`` is derived from it), the principal point at the image's
        centre, no distortion."""
        w, h = IMAGE_SIZE
        k = np.array([[FOCAL_PX, 0.0, (w - 1) / 2], [0.0, FOCAL_PX, (h - 1) / 2], [0.0, 0.0, 1.0]])
        return CameraCalibration(k, np.zeros(5), IMAGE_SIZE)

    def mjcf(self) -> str:
        """The ``<camera>`` element: MuJoCo's camera looks along its -z, its image's x right
        and y up (OpenCV's: z forward, y down)."""
        r, t = self.pose.rotation_translation()
        position = -r.T @ t / 1000.0
        axes = np.concatenate([r[0], -r[1]])
        fovy = math.degrees(2 * math.atan(IMAGE_SIZE[1] / 2 / FOCAL_PX))
        return (f'<camera name="{self.name}" pos="{_numbers(position)}" xyaxes="{_numbers(axes)}" fovy="{fovy:.6f}" '
                f'resolution="{IMAGE_SIZE[0]} {IMAGE_SIZE[1]}"/>')


def scene_cameras(layout: BoardLayout) -> tuple[SceneCamera, ...]:
    """The robot's camera (across the table, 560 mm from the board's centre, tilted 35 degrees
    from the vertical) and the overhead one (700 mm straight above the board's centre)."""
    centre = (layout.width_mm / 2, layout.height_mm / 2)
    return (SceneCamera("robot", CameraPose.looking_at(centre, 560.0, 35.0, 90.0)),
            SceneCamera("overhead", CameraPose.looking_at(centre, 700.0, 0.0, 90.0)))


def _numbers(values) -> str:  # noqa: ANN001
    return " ".join(f"{float(v):.6g}" for v in values)


def cube_body(cube: str) -> str:
    """The name of a cube's body (and of its free joint, ``<body>:joint``) in the scene."""
    return f"cube:{cube}"


def scene_xml(layout: BoardLayout) -> str:
    """The MJCF of ``layout``'s scene (its textures are the files :func:`write_scene` writes
    beside it)."""
    sheet, to_board = sheet_texture(layout)
    sheet_w, sheet_h = sheet.shape[1] / TEXTURE_PPM / 1000, sheet.shape[0] / TEXTURE_PPM / 1000
    x0, y1 = (to_board[0, 2] - 0.5 / TEXTURE_PPM) / 1000, (to_board[1, 2] + 0.5 / TEXTURE_PPM) / 1000
    sheet_centre = (x0 + sheet_w / 2, y1 - sheet_h / 2)
    half_cube = layout.cube_mm / 2000
    table = (sheet_w / 2 + TABLE_BORDER_MM / 1000, sheet_h / 2 + TABLE_BORDER_MM / 1000, TABLE_MM / 2000)
    textures, bodies = [], []
    places = beside_board(layout, layout.puzzle.size)
    for cube, (x, y) in zip(layout.puzzle.cubes, places):
        textures.append(f'<texture name="{cube.name}" type="cube" fileright="{cube.name}.side.png" fileleft="{cube.name}.side.png" '
                        f'fileup="{cube.name}.side.png" filedown="{cube.name}.side.png" filefront="{cube.name}.top.png" '
                        f'fileback="{cube.name}.side.png"/>')
        textures.append(f'<material name="{cube.name}" texture="{cube.name}"/>')
        bodies.append(f'<body name="{cube_body(cube.name)}" pos="{_numbers((x / 1000, y / 1000, half_cube))}">'
                      f'<freejoint name="{cube_body(cube.name)}:joint"/>'
                      f'<geom type="box" size="{_numbers((half_cube,) * 3)}" material="{cube.name}" mass="{CUBE_KG}" '
                      'friction="0.8 0.01 0.001"/></body>')
    cameras = "\n    ".join(c.mjcf() for c in scene_cameras(layout))
    body_text = "\n    ".join(bodies)
    texture_text = "\n    ".join(textures)
    return f"""<mujoco model={quoteattr(f"hrcopt lab: {layout.puzzle.id}")}>
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <custom><text name="{PUZZLE_TEXT}" data={quoteattr(layout.puzzle.id)}/></custom>
  <visual>
    <global offwidth="{IMAGE_SIZE[0]}" offheight="{IMAGE_SIZE[1]}"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="sheet" type="2d" file="sheet.png"/>
    <material name="sheet" texture="sheet" texrepeat="1 1" texuniform="false" specular="0"/>
    <material name="table" rgba="0.46 0.41 0.36 1" specular="0"/>
    {texture_text}
  </asset>
  <worldbody>
    <light name="ceiling" pos="{_numbers((sheet_centre[0], sheet_centre[1], 1.6))}" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <geom name="table" type="box" pos="{_numbers((sheet_centre[0], sheet_centre[1], -table[2]))}" size="{_numbers(table)}" material="table" friction="0.8 0.01 0.001"/>
    <geom name="sheet" type="plane" pos="{_numbers((sheet_centre[0], sheet_centre[1], 0.0002))}" size="{_numbers((sheet_w / 2, sheet_h / 2, 0.01))}" material="sheet" contype="0" conaffinity="0"/>
    {cameras}
    {body_text}
  </worldbody>
</mujoco>
"""


def scene_puzzle(scene: str | Path) -> str:
    """The id of the puzzle a scene file was built for (its ``hrcopt.puzzle`` text); a file that
    is not a scene of hrcopt raises :class:`SceneError`."""
    import xml.etree.ElementTree as ElementTree

    path = Path(scene)
    if not path.is_file():
        raise SceneError(f"no scene file {str(path)!r}; write one with hrcopt lab scene PUZZLE --out DIR")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise SceneError(f"{path}: not an MJCF file ({exc})") from None
    text = root.find(f"./custom/text[@name='{PUZZLE_TEXT}']")
    if root.tag != "mujoco" or text is None or not text.get("data"):
        raise SceneError(f"{path}: not a scene of hrcopt (no {PUZZLE_TEXT} text); write one with hrcopt lab scene")
    return str(text.get("data"))


def write_scene(layout: BoardLayout, out: str | Path) -> Path:
    """Write ``layout``'s scene into the folder ``out`` (as a whole: an interrupted write leaves
    the old folder as it was): ``scene.xml``, ``sheet.png``, each cube's ``<cube>.top.png``
    (its sticker) and ``<cube>.side.png`` (its colour), and ``<camera>.calibration.json`` for each
    camera. Returns the path of ``scene.xml``."""
    import cv2

    sheet, _ = sheet_texture(layout)
    images = {"sheet.png": sheet}
    for cube in layout.puzzle.cubes:
        top = sticker_texture(layout, layout.cube_marker_id(cube.name))
        images[f"{cube.name}.top.png"] = top
        images[f"{cube.name}.side.png"] = np.full_like(top, np.round(hex_bgr(cube.colour)).astype(np.uint8))
    out = Path(out)
    with whole_folder(out) as new:
        for name, image in images.items():
            if not cv2.imwrite(str(new.path / name), image):
                raise SceneError(f"cannot write {str(out / name)!r}")
        (new.path / SCENE_FILE).write_text(scene_xml(layout), encoding="utf-8")
        for camera in scene_cameras(layout):
            camera.calibration().save(new.path / f"{camera.name}.calibration.json")
    return out / SCENE_FILE

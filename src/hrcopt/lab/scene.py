"""The lab's scene in MJCF (MuJoCo's model format), built from a puzzle's board file
(:mod:`hrcopt.robot.board`): the table, the printed sheet with its board markers as a texture
(the sheet ``hrcopt board print`` draws: DICT_4X4_50, the same geometry), one free cube of
``cube_mm`` per cube of the puzzle with its marker sticker on its top face, standing in a row in
front of the sheet, the robot (:func:`robot_mjcf`: a mast carrying its head camera and a small
arm with a two-finger gripper beside it, across the table from the participant), the
participant's hand (:func:`hand_mjcf`, a kinematic body on their side of the table), and two
cameras:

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
#: the robot's arm (mm): its base beside the robot's camera, from the board's centre; the
#: shoulder's height over the table, the upper arm's and the forearm's lengths, and the gripper's
#: from the wrist's axis to the point between its fingertips (where a gripped cube's centre is)
ARM_BASE_MM, SHOULDER_MM, UPPER_ARM_MM, FOREARM_MM, GRIPPER_MM = (160.0, 330.0), 150.0, 330.0, 330.0, 100.0
#: the arm's joints: the base's yaw (0: the arm pointing along +x), the shoulder's and the elbow's
#: pitch (0: the link upright; positive, leaning along the arm's direction), the wrist's pitch,
#: and each finger's slide (the gap from the gripper's middle to the finger's inner face, m);
#: each with its limits (rad; m for the fingers)
ARM_JOINTS = {"yaw": (-2.9, 0.3), "shoulder": (-0.5, 1.4), "elbow": (0.3, 2.8), "wrist": (-0.3, 1.7)}
FINGER_RANGE = (0.018, 0.034)
#: the arm at rest, folded on the robot's side of its base, out of its camera's view (rad)
ARM_REST = {"yaw": 0.0, "shoulder": -0.2, "elbow": 2.6, "wrist": math.pi + 0.2 - 2.6}
#: where the participant's hand rests (mm from the board's centre, and over the table: the point
#: between thumb and finger, where a held cube's centre is): on their side of the table, out of
#: the robot's camera's view
HAND_REST_MM = (0.0, -470.0, 220.0)
#: the hand's and the robot's colours
SKIN_RGBA, ROBOT_RGBA, GRIPPER_RGBA = "0.87 0.68 0.56 1", "0.82 0.84 0.87 1", "0.25 0.27 0.30 1"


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


def arm_joint(name: str) -> str:
    """The name of a joint of the robot's arm in the scene (``yaw``, ..., ``finger_left``)."""
    return f"arm:{name}"


#: the arm's site between the gripper's fingertips, and the participant's hand's (mocap) body
GRIP_SITE, HAND_BODY = "arm:grip", "hand"


def robot_mjcf(layout: BoardLayout, camera: SceneCamera) -> str:
    """The robot: a mast up to a head around ``camera`` (behind its lens), and beside it an arm
    on a turret (:data:`ARM_JOINTS`: yaw, shoulder, elbow, wrist, each a hinge within its limits)
    with a two-finger gripper (two slides). Its geoms touch nothing (the arm is moved along its
    trajectory, :mod:`hrcopt.lab.robot`; a cube in its grip is carried with it) and its bodies are
    compensated for gravity, so physics leaves it where it is put."""
    r, t = camera.pose.rotation_translation()
    lens = -r.T @ t / 1000.0
    head = lens - r[2] * 0.055
    bx, by = layout.width_mm / 2000 + ARM_BASE_MM[0] / 1000, layout.height_mm / 2000 + ARM_BASE_MM[1] / 1000
    s, l1, l2, g = SHOULDER_MM / 1000, UPPER_ARM_MM / 1000, FOREARM_MM / 1000, GRIPPER_MM / 1000
    ghost = 'contype="0" conaffinity="0"'

    def hinge(name: str, axis: str) -> str:
        lo, hi = ARM_JOINTS[name]
        return f'<joint name="{arm_joint(name)}" type="hinge" axis="{axis}" range="{lo:g} {hi:g}" limited="true" damping="1"/>'

    def finger(side: str, sign: int) -> str:
        lo, hi = FINGER_RANGE
        return (f'<body name="arm:finger_{side}" pos="0 0 {g - 0.03:g}" gravcomp="1">'
                f'<joint name="{arm_joint("finger_" + side)}" type="slide" axis="{sign} 0 0" range="{lo:g} {hi:g}" limited="true" damping="1"/>'
                f'<geom type="box" pos="{sign * 0.006:g} 0 0.008" size="0.006 0.011 0.024" rgba="{GRIPPER_RGBA}" mass="0.05" {ghost}/></body>')

    return f"""<body name="robot:mast" pos="{_numbers((head[0], head[1] + 0.03, 0))}">
      <geom type="cylinder" pos="0 0 {(head[2] - 0.05) / 2:g}" size="0.025 {(head[2] - 0.05) / 2:g}" rgba="{ROBOT_RGBA}" {ghost}/>
    </body>
    <geom name="robot:head" type="box" pos="{_numbers(head)}" size="0.045 0.045 0.045" xyaxes="{_numbers(np.concatenate([r[0], -r[1]]))}" rgba="{ROBOT_RGBA}" {ghost}/>
    <body name="arm:base" pos="{_numbers((bx, by, 0))}">
      <geom type="cylinder" pos="0 0 0.02" size="0.07 0.02" rgba="{GRIPPER_RGBA}" {ghost}/>
      <body name="arm:turret" gravcomp="1">
        {hinge("yaw", "0 0 1")}
        <geom type="cylinder" pos="0 0 {s / 2:g}" size="0.045 {s / 2:g}" rgba="{ROBOT_RGBA}" mass="2" {ghost}/>
        <body name="arm:upper" pos="0 0 {s:g}" gravcomp="1">
          {hinge("shoulder", "0 1 0")}
          <geom type="capsule" fromto="0 0 0 0 0 {l1:g}" size="0.032" rgba="{ROBOT_RGBA}" mass="1.5" {ghost}/>
          <body name="arm:fore" pos="0 0 {l1:g}" gravcomp="1">
            {hinge("elbow", "0 1 0")}
            <geom type="capsule" fromto="0 0 0 0 0 {l2:g}" size="0.026" rgba="{ROBOT_RGBA}" mass="1" {ghost}/>
            <body name="arm:hand" pos="0 0 {l2:g}" gravcomp="1">
              {hinge("wrist", "0 1 0")}
              <geom type="cylinder" fromto="0 -0.03 0 0 0.03 0" size="0.028" rgba="{GRIPPER_RGBA}" mass="0.3" {ghost}/>
              <geom type="box" pos="0 0 {g - 0.045:g}" size="0.045 0.02 0.012" rgba="{GRIPPER_RGBA}" mass="0.2" {ghost}/>
              <geom type="capsule" fromto="0 0 0 0 0 {g - 0.05:g}" size="0.018" rgba="{GRIPPER_RGBA}" mass="0.1" {ghost}/>
              <site name="{GRIP_SITE}" pos="0 0 {g:g}" size="0.004"/>
              {finger("left", -1)}
              {finger("right", 1)}
            </body>
          </body>
        </body>
      </body>
    </body>"""


def hand_rest_m(layout: BoardLayout) -> np.ndarray:
    """Where the participant's hand rests in the board frame (m)."""
    return np.array([layout.width_mm / 2 + HAND_REST_MM[0], layout.height_mm / 2 + HAND_REST_MM[1], HAND_REST_MM[2]]) / 1000


def hand_mjcf(layout: BoardLayout) -> str:
    """The participant's hand: a kinematic (mocap) body whose origin is the point between its
    thumb and index finger, where a held cube's centre is; its palm rests behind and above a held
    cube (on the participant's side), its forearm reaches back to them. It touches nothing: a
    cube it holds is carried with it, one it lets go of falls where physics takes it."""
    ghost = f'contype="0" conaffinity="0" rgba="{SKIN_RGBA}"'
    fingers = "".join(f'<geom type="capsule" fromto="{x:g} -0.05 0.045 {x:g} -0.018 0.028" size="0.0075" {ghost}/>' for x in (-0.012, 0.004))
    return f"""<body name="{HAND_BODY}" mocap="true" pos="{_numbers(hand_rest_m(layout))}">
      <geom type="box" pos="0 -0.07 0.045" size="0.042 0.045 0.014" euler="0.25 0 0" {ghost}/>
      <geom type="capsule" fromto="0.028 -0.04 0.04 0.028 0.0 0.006" size="0.008" {ghost}/>
      <geom type="capsule" fromto="-0.03 -0.045 0.035 -0.029 -0.004 0.008" size="0.009" {ghost}/>
      {fingers}
      <geom type="capsule" fromto="0 -0.11 0.055 0 -0.34 0.16" size="0.033" {ghost}/>
    </body>"""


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
    robot = robot_mjcf(layout, next(c for c in scene_cameras(layout) if c.name == "robot"))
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
    {robot}
    {hand_mjcf(layout)}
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

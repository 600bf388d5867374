"""The lab's scene running in MuJoCo: the simulation's clock (the study's clock in a simulated
session, :class:`hrcopt.study.simulate.SimulatedClock`: a turn lasts what the participant and
the robot take, not what the computer takes), where the cubes stand, the robot's arm and the
participant's hand put where their motions take them, a cube held (carried with a hand or the
gripper) or let go of (physics deciding where it lands and settles), and what a camera of the
scene sees (:class:`MujocoCamera`, the loop's ``mujoco:`` camera).

MuJoCo is imported here only (the ``lab`` extra); it renders offscreen with ``MUJOCO_GL=egl``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from hrcopt.lab.scene import ARM_JOINTS, ARM_REST, FINGER_RANGE, GRIP_SITE, HAND_BODY, IMAGE_SIZE, SceneError, arm_joint, cube_body, scene_puzzle
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.camera import CameraError
from hrcopt.study.puzzles import Puzzle, PuzzleBoard
from hrcopt.study.simulate import SimulatedClock

#: seconds of physics after a cube is let go of (it comes to rest well within them)
SETTLE_S = 0.3
#: the arm's joints in the scene: its hinges, then the gripper's two fingers
ARM_JOINT_NAMES = (*ARM_JOINTS, "finger_left", "finger_right")
#: how far above its resting height a cube is let go (mm)
RELEASE_MM = 1.0


def import_mujoco():  # noqa: ANN201
    """MuJoCo, rendering offscreen with EGL unless ``MUJOCO_GL`` says otherwise; a clear error
    when the ``lab`` extra is not installed."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError as exc:
        raise SceneError(f"the simulated lab needs MuJoCo: pip install -e '.[lab]' ({exc})") from None
    return mujoco


class LabSimulation:
    """A scene written by :func:`hrcopt.lab.scene.write_scene`, loaded from ``scene.xml``, with
    the puzzle it was built for (its ``hrcopt.puzzle`` text must name ``puzzle``)."""

    def __init__(self, scene: str | Path, puzzle: Puzzle, clock: SimulatedClock | None = None) -> None:
        mujoco = import_mujoco()
        self.path = Path(scene)
        built_for = scene_puzzle(self.path)
        if built_for != puzzle.id:
            raise SceneError(f"{self.path} is the scene of {built_for!r}, the session's puzzle is {puzzle.id!r}")
        try:
            self.model = mujoco.MjModel.from_xml_path(str(self.path))
        except ValueError as exc:
            raise SceneError(f"{self.path}: not a MuJoCo scene ({str(exc).splitlines()[0]})") from None
        self.layout = BoardLayout.from_puzzle(puzzle)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.clock = clock if clock is not None else SimulatedClock()
        self._mujoco = mujoco
        self._joints = {c.name: self.model.joint(f"{cube_body(c.name)}:joint") for c in puzzle.cubes}
        try:
            self._arm = {n: self.model.joint(arm_joint(n)).qposadr[0] for n in ARM_JOINT_NAMES}
            self._hand = int(self.model.body(HAND_BODY).mocapid[0])
        except KeyError:
            raise SceneError(f"{self.path} has no robot arm or hand; write it again with hrcopt lab scene") from None
        self._grip = self.model.site(GRIP_SITE).id
        #: what moves on its own with the clock (a participant's hand): each brought to the clock's
        #: time before a camera looks
        self.movers: list[Callable[[], None]] = []
        self.rest()
        self.home = {c: self.position_mm(c)[:2] for c in self._joints}

    def reset(self, clock: SimulatedClock) -> None:
        """The scene as it was built (every cube in front of the sheet, the arm and the hand at
        rest), on ``clock``: a new session in the same scene."""
        self._mujoco.mj_resetData(self.model, self.data)
        self.rest()
        self.movers.clear()
        self.clock = clock

    def rest(self) -> None:
        """The arm at rest (:data:`hrcopt.lab.scene.ARM_REST`, the gripper open) and the hand
        where the scene puts it, out of the robot camera's view."""
        self.data.mocap_pos[self._hand] = self.model.body(HAND_BODY).pos
        self.pose_arm({**ARM_REST, "finger_left": FINGER_RANGE[1], "finger_right": FINGER_RANGE[1]})

    # -- the robot's arm and the participant's hand ----------------------------------------------------
    def pose_arm(self, joints: Mapping[str, float]) -> None:
        """Put the arm's ``joints`` (rad; m for the fingers) where given, at rest."""
        for name, value in joints.items():
            self.data.qpos[self._arm[name]] = value
        self.data.qvel[:] = 0.0
        self._mujoco.mj_forward(self.model, self.data)

    def arm_pose(self) -> dict[str, float]:
        return {n: float(self.data.qpos[adr]) for n, adr in self._arm.items()}

    def grip_mm(self) -> np.ndarray:
        """Where the point between the gripper's fingertips is (mm)."""
        return self.data.site_xpos[self._grip] * 1000.0

    def grip_yaw_deg(self) -> float:
        """The gripper's heading about the vertical (degrees)."""
        x_axis = self.data.site_xmat[self._grip].reshape(3, 3)[:, 0]
        return math.degrees(math.atan2(x_axis[1], x_axis[0]))

    def move_hand(self, x_mm: float, y_mm: float, z_mm: float) -> None:
        """Put the participant's hand (the point between its thumb and finger) at (x, y, z) mm."""
        self.data.mocap_pos[self._hand] = (x_mm / 1000, y_mm / 1000, z_mm / 1000)
        self._mujoco.mj_forward(self.model, self.data)

    def yaw_deg(self, cube: str) -> float:
        """A cube's heading about the vertical (degrees)."""
        adr = self._joints[cube].qposadr[0]
        w, x, y, z = self.data.qpos[adr + 3:adr + 7]
        return math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))

    # -- the cubes ---------------------------------------------------------------------------------
    def position_mm(self, cube: str) -> tuple[float, float, float]:
        """Where a cube's centre is, in the board frame (mm)."""
        adr = self._joints[cube].qposadr[0]
        x, y, z = self.data.qpos[adr:adr + 3] * 1000.0
        return float(x), float(y), float(z)

    def set_down(self, cube: str, x_mm: float, y_mm: float, yaw_deg: float = 0.0, drop_mm: float = RELEASE_MM,
                 velocity_mm_s: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Let go of ``cube`` upright over (x, y), its bottom ``drop_mm`` above the table, moving
        at ``velocity_mm_s`` (the hand's or the gripper's), then let physics take it for
        :data:`SETTLE_S` seconds (physics time: the simulation's clock is the caller's): where it
        lands, and what it pushes, is physics'."""
        self.hold(cube, x_mm, y_mm, drop_mm, yaw_deg)
        dof = self._joints[cube].dofadr[0]
        self.data.qvel[dof:dof + 3] = np.asarray(velocity_mm_s, float) / 1000.0
        for _ in range(int(round(SETTLE_S / self.model.opt.timestep))):
            self._mujoco.mj_step(self.model, self.data)

    def hold(self, cube: str, x_mm: float, y_mm: float, height_mm: float, yaw_deg: float = 0.0) -> None:
        """A hand or the gripper holds ``cube`` upright, turned by ``yaw_deg``, with its bottom
        ``height_mm`` above the table at (x, y) (kinematic: physics does not run while it is
        held; :meth:`set_down` lets go of it)."""
        joint = self._joints[cube]
        adr, dof = joint.qposadr[0], joint.dofadr[0]
        a = math.radians(yaw_deg) / 2
        self.data.qpos[adr:adr + 7] = (x_mm / 1000, y_mm / 1000, (self.layout.cube_mm / 2 + height_mm) / 1000,
                                       math.cos(a), 0.0, 0.0, math.sin(a))
        self.data.qvel[dof:dof + 6] = 0.0
        self._mujoco.mj_forward(self.model, self.data)

    def board(self) -> PuzzleBoard:
        """The board as it stands in the scene (the truth, not what a camera sees): each cube
        standing on the table with its centre within ``tolerance_mm`` of a slot's is in it (a
        cube held above the board is in none)."""
        placed = []
        for cube in self._joints:
            x, y, z = self.position_mm(cube)
            if z > self.layout.cube_mm / 2 + RELEASE_MM:
                continue
            slot, d = min(((s, math.dist((x, y), xy)) for s, xy in self.layout.slots.items()), key=lambda q: q[1])
            if d <= self.layout.tolerance_mm:
                placed.append((slot, cube))
        return PuzzleBoard.from_positions(self.layout.puzzle, placed)

    def camera(self, name: str = "robot") -> MujocoCamera:
        return MujocoCamera(self, name)


class MujocoCamera:
    """A camera of the scene (``--camera mujoco:SCENE.xml`` for the robot's, ``#overhead`` for
    the other): each capture renders the scene as it stands (BGR, 640 x 480) and records the
    render's time."""

    def __init__(self, simulation: LabSimulation, name: str) -> None:
        self.simulation, self.name = simulation, name
        try:
            simulation.model.camera(name)
        except KeyError:
            names = ", ".join(simulation.model.camera(k).name for k in range(simulation.model.ncam))
            raise CameraError(f"{simulation.path} has no camera {name!r}; expected one of {names}") from None
        try:
            self.renderer = simulation._mujoco.Renderer(simulation.model, IMAGE_SIZE[1], IMAGE_SIZE[0])
        except Exception as exc:  # the GL context: MuJoCo raises what the platform gives
            raise CameraError(f"MuJoCo cannot render offscreen (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}") from None
        self.render_s: list[float] = []

    def capture(self) -> np.ndarray:
        for catch_up in self.simulation.movers:
            catch_up()
        began = time.perf_counter()
        self.renderer.update_scene(self.simulation.data, self.name)
        image = np.ascontiguousarray(self.renderer.render()[:, :, ::-1])
        self.render_s.append(time.perf_counter() - began)
        return image

    def close(self) -> None:
        self.renderer.close()

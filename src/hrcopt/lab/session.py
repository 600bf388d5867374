"""A session of the simulated lab through the robot loop a lab runs (:mod:`hrcopt.robot.loop`):
the scene's camera (``mujoco:SCENE.xml``, ``#CAMERA`` for another than the robot's) seen through
the ArUco perceiver with the camera's calibration file, the scripted participant's turn ending
when their move is made, the simulation's clock for every wait (a board taken again
``recapture_s`` later is the scene a simulated half second later). The robot carries out its
own instructions (:class:`hrcopt.lab.robot.SimRobot`): the loop does not wait for a human to
carry them out, it looks once they are done."""

from __future__ import annotations

from pathlib import Path

from hrcopt.lab.participant import ScriptedParticipant
from hrcopt.lab.scene import SceneError
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, Perceiver
from hrcopt.robot.sources import BoardCamera


def parse_camera(spec: str) -> tuple[Path, str]:
    """``SCENE.xml`` (the robot's camera) or ``SCENE.xml#CAMERA``: the scene file and the camera."""
    scene, _, camera = spec.partition("#")
    if not scene:
        raise SceneError(f"--camera mujoco: needs the scene file, mujoco:SCENE.xml or mujoco:SCENE.xml#CAMERA, got {spec!r}")
    return Path(scene), camera or "robot"


def simulated_board(simulation: LabSimulation, camera: str, perceiver: Perceiver, participant: ScriptedParticipant,
                    settle_s: float = SETTLE_S, min_frames: int = MIN_FRAMES) -> BoardCamera:
    """The loop's source for a simulated session: the board seen by the scene's ``camera``,
    decided on once settled (``settle_s``, ``min_frames``) on the simulation's clock."""
    clock = simulation.clock
    return BoardCamera(simulation.camera(camera), perceiver, participant.end_turn, pause=clock.advance, clock=clock,
                       instruction_wait_s=0.0, settle_s=settle_s, min_frames=min_frames)

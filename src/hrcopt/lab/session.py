"""A session of the simulated lab through the robot loop a lab runs (:mod:`hrcopt.robot.loop`):
the scene's camera (``mujoco:SCENE.xml``, ``#CAMERA`` for another than the robot's) seen through
the ArUco perceiver with the camera's calibration file, the scripted participant's turn ending
when their move is made, the simulation's clock for every wait (a board taken again
``recapture_s`` later is the scene a simulated half second later). The robot carries out its
own instructions (:class:`hrcopt.lab.robot.SimRobot`): the loop does not wait for a human to
carry them out, it looks once they are done.

:class:`LabSessions` plays the sessions of ``study simulate``'s participants (drawn from a
population, :func:`hrcopt.study.simulate.simulate_study`) in the scenes of their puzzles
(``hrcopt lab run``): the same participants, the same draws, each session through the robot loop
instead of the session code alone."""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from hrcopt.humans.population import LognormalDuration
from hrcopt.lab.participant import ModelParticipant, ScriptedParticipant
from hrcopt.lab.robot import SimRobot
from hrcopt.lab.scene import SCENE_FILE, SceneError, write_scene
from hrcopt.lab.simulation import LabSimulation, MujocoCamera
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.loop import RobotLoop
from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, CameraCalibration, Perceiver
from hrcopt.robot.sources import BoardCamera
from hrcopt.study.session import Study
from hrcopt.study.simulate import SimulatedClock


def parse_camera(spec: str) -> tuple[Path, str]:
    """``SCENE.xml`` (the robot's camera) or ``SCENE.xml#CAMERA``: the scene file and the camera."""
    scene, _, camera = spec.partition("#")
    if not scene:
        raise SceneError(f"--camera mujoco: needs the scene file, mujoco:SCENE.xml or mujoco:SCENE.xml#CAMERA, got {spec!r}")
    return Path(scene), camera or "robot"


def simulated_board(view: MujocoCamera, perceiver: Perceiver, participant: ScriptedParticipant | ModelParticipant,
                    settle_s: float = SETTLE_S, min_frames: int = MIN_FRAMES) -> BoardCamera:
    """The loop's source for a simulated session: the board seen by ``view``, a camera of the
    scene, decided on once settled (``settle_s``, ``min_frames``) on the simulation's clock."""
    clock = view.simulation.clock
    return BoardCamera(view, perceiver, participant.end_turn, pause=clock.advance, clock=clock, instruction_wait_s=0.0,
                       settle_s=settle_s, min_frames=min_frames)


class LabSessions:
    """Plays a simulated participant's session (a :data:`hrcopt.study.simulate.SessionPlayer`) in
    the scene of its puzzle, written into ``scenes/<puzzle>/`` the first time it is needed (then
    loaded once, and reset for each session), seen by ``camera`` through its calibration file;
    the robot's durations are the session's; where the participants' hands set the cubes down is
    drawn from ``hand_seed``; ``on_session`` (optional) is told each session played (its id and
    puzzle). Counts the frames rendered (``frames``) and their render time (``render_s``);
    :meth:`close` frees the renderers."""

    def __init__(self, scenes: str | Path, camera: str = "robot", hand_seed: int = 0,
                 on_session: Callable[[str, str], None] | None = None) -> None:
        self.scenes, self.camera, self.on_session = Path(scenes), camera, on_session
        self.hand = np.random.default_rng(hand_seed)
        self._labs: dict[str, tuple[LabSimulation, MujocoCamera, Perceiver]] = {}

    @property
    def frames(self) -> int:
        return sum(len(view.render_s) for _, view, _ in self._labs.values())

    @property
    def render_s(self) -> float:
        return sum(sum(view.render_s) for _, view, _ in self._labs.values())

    def _lab(self, layout: BoardLayout, clock: SimulatedClock) -> tuple[LabSimulation, MujocoCamera, Perceiver]:
        found = self._labs.get(layout.puzzle.id)
        if found is not None:
            found[0].reset(clock)
            return found
        scene = self.scenes / layout.puzzle.id / SCENE_FILE
        if not scene.is_file():
            write_scene(layout, scene.parent)
        simulation = LabSimulation(scene, layout.puzzle, clock)
        perceiver = Perceiver(layout, CameraCalibration.load(scene.parent / f"{self.camera}.calibration.json"))
        self._labs[layout.puzzle.id] = found = (simulation, simulation.camera(self.camera), perceiver)
        return found

    def __call__(self, study: Study, session_id: str, theta: Mapping[str, float], durations: Mapping[str, LognormalDuration],
                 clock: SimulatedClock, rng: np.random.Generator) -> None:
        row = study.session_row(session_id)
        simulation, view, perceiver = self._lab(BoardLayout.from_puzzle(study.puzzle_of(row)), clock)
        participant = ModelParticipant(simulation, theta, durations, rng, self.hand)
        source = simulated_board(view, perceiver, participant)
        RobotLoop(study, session_id, source, SimRobot(simulation, study.setting_of(row).durations, io.StringIO())).run()
        if self.on_session is not None:
            self.on_session(session_id, simulation.layout.puzzle.id)

    def close(self) -> None:
        for _, view, _ in self._labs.values():
            view.close()
        self._labs.clear()

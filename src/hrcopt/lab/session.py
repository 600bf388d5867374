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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcopt.humans.population import LognormalDuration
from hrcopt.lab.participant import ModelParticipant, ScriptedParticipant
from hrcopt.lab.robot import SimRobot
from hrcopt.lab.scene import SCENE_FILE, SceneError, write_scene
from hrcopt.lab.simulation import LabSimulation, MujocoCamera
from hrcopt.robot.board import BoardLayout
from hrcopt.robot.loop import Decision, Move, PointTarget, Recorder, RobotLoop
from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, CameraCalibration, Perceiver, PuzzleState
from hrcopt.robot.sources import RECAPTURE_S, BoardCamera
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
    scene, decided on once settled (``settle_s``, ``min_frames``) on the simulation's clock;
    while the robot waits to look again, the participant carries on."""
    return BoardCamera(view, perceiver, participant.end_turn, pause=participant.carry_on, clock=view.simulation.clock,
                       instruction_wait_s=0.0, settle_s=settle_s, min_frames=min_frames)


@dataclass
class PerceptionTally:
    """A recorder of the robot loop (:class:`hrcopt.robot.loop.Recorder`) that holds each board
    the loop perceived against the board as it stood in ``simulation`` when the frame was taken:
    ``right`` (exact, and the slots as they stood), ``wrong`` (exact, and not: the perceiver
    confidently wrong, which must never happen), ``unsure`` (not exact: the loop looks again);
    it passes all it is told on to ``then`` (a session's recording, ``--record``), if any."""

    simulation: LabSimulation | None = None
    right: int = 0
    wrong: int = 0
    unsure: int = 0
    then: Recorder | None = None

    def frame(self, image: object, state: PuzzleState, stamp_s: float) -> None:
        if self.simulation is None:
            raise SceneError("a perception tally needs the simulation whose frames it checks")
        if not state.exact:
            self.unsure += 1
        elif state.by_slot == self.simulation.board().by_slot:
            self.right += 1
        else:
            self.wrong += 1
        if self.then is not None:
            self.then.frame(image, state, stamp_s)

    def begin(self, loop: RobotLoop) -> None:
        if self.then is not None:
            self.then.begin(loop)

    def turn_end(self, timed_out: bool) -> None:
        if self.then is not None:
            self.then.turn_end(timed_out)

    def move(self, move: Move) -> None:
        if self.then is not None:
            self.then.move(move)

    def decision(self, decision: Decision, turn: dict) -> None:
        if self.then is not None:
            self.then.decision(decision, turn)

    def say(self, text: str) -> None:
        if self.then is not None:
            self.then.say(text)

    def point(self, target: PointTarget) -> None:
        if self.then is not None:
            self.then.point(target)

    def close(self) -> None:
        """Close the session's recording, if any (the tally goes on over the next session)."""
        if self.then is not None:
            self.then.close()
            self.then = None


class LabSessions:
    """Plays a simulated participant's session (a :data:`hrcopt.study.simulate.SessionPlayer`) in
    the scene of its puzzle, written into ``scenes/<puzzle>/`` the first time it is needed (then
    loaded once, and reset for each session), seen by ``camera`` through its calibration file;
    the robot's durations are the session's; how the participants' hands move the cubes is
    drawn from ``hand_seed``, as are their hesitations (``hold_probability``: a cube still held
    over its slot at the end of the turn); ``on_session`` (optional) is told each session played
    (its id and puzzle). Counts the frames rendered (``frames``) and their render time
    (``render_s``), and tallies what the perceiver made of each: the frames the loop perceived on
    (``perception``: the hand still going back to rest in the first of them), and the frames
    taken along each hand's move every ``move_frame_s`` (``moving``: the loop's frame interval,
    decimated; the hand over the board, a cube in it); with ``record`` (a folder), each session
    is recorded as ``record/<session id>.mcap`` (:class:`hrcopt.robot.recording.SessionRecorder`,
    which ``hrcopt robot replay`` plays again); :meth:`close` frees the renderers."""

    def __init__(self, scenes: str | Path, camera: str = "robot", hand_seed: int = 0,
                 on_session: Callable[[str, str], None] | None = None, hold_probability: float = 0.0,
                 move_frame_s: float = 2 * RECAPTURE_S, record: str | Path | None = None) -> None:
        self.scenes, self.camera, self.on_session = Path(scenes), camera, on_session
        self.record = None if record is None else Path(record)
        self.hold_probability, self.move_frame_s = hold_probability, move_frame_s
        self.perception, self.moving = PerceptionTally(), PerceptionTally()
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

        def watch(t: float) -> None:  # t s into the participant's move, which began at the clock's time
            image = view.capture()
            self.moving.frame(image, perceiver.perceive(image), simulation.clock() + t)

        participant = ModelParticipant(simulation, theta, durations, rng, self.hand, hold_probability=self.hold_probability,
                                       watch=watch, frame_s=self.move_frame_s)
        source = simulated_board(view, perceiver, participant)
        self.perception.simulation = self.moving.simulation = simulation
        robot = SimRobot(simulation, study.setting_of(row).durations, io.StringIO())
        if self.record is not None:
            from hrcopt.robot.recording import SessionRecorder

            self.perception.then = SessionRecorder(self.record / f"{session_id}.mcap")
        RobotLoop(study, session_id, source, robot, recorder=self.perception).run()
        if self.on_session is not None:
            self.on_session(session_id, simulation.layout.puzzle.id)

    def close(self) -> None:
        for _, view, _ in self._labs.values():
            view.close()
        self._labs.clear()

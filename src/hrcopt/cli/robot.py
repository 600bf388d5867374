"""``hrcopt board print``, ``hrcopt board render``, ``hrcopt perceive``, ``hrcopt robot run``,
``hrcopt robot replay``, ``hrcopt robot calibrate`` and ``hrcopt robot check-pointing``: the robot's side of the real experiment (Supplementary Sec. 2,
Fig. S1). Thin shells over :mod:`hrcopt.robot`; OpenCV, rospy and qi are imported inside the
commands, so that ``hrcopt --help`` stays fast."""

import json
import math
import sys
from pathlib import Path

import typer

from hrcopt.cli.app import I1_HELP, I2_HELP, PLAIN_HELP, app, emit_json, output_file, output_folder, study_case
from hrcopt.errors import HrcoptError

board_app = typer.Typer(help="The printed board: print it, render camera images of it.", no_args_is_help=True,
                        rich_markup_mode=PLAIN_HELP)
robot_app = typer.Typer(help="Run the robot's side of a session (camera, perception, decision, speech and pointing).",
                        no_args_is_help=True, rich_markup_mode=PLAIN_HELP)
app.add_typer(board_app, name="board")
app.add_typer(robot_app, name="robot")

PUZZLES_HELP = "A directory of extra puzzle .toml files (same id replaces)."
CALIBRATION_HELP = "A camera calibration file (hrcopt robot calibrate); without it the focal length is estimated from the board."
ROBOT_NAO_HELP = "The Nao whose top camera is --camera nao: nao://HOST:9559."
BOARD_IN_ROBOT_HELP = ("Nao: the board frame in the robot's frame: x,y,z of marker 0's centre (m) and the angle of the board's "
                       "x axis (degrees), or a .json file of hrcopt robot check-pointing (default 0.62,-0.115,0,90: the sheet "
                       "upright for the participant across the table, marker 0 at the robot's front right).")
POSTURE_HELP = ("Nao: the posture to take after waking up: Stand (the default), StandInit, StandZero, Crouch, Sit, SitRelax, "
                "or none (keep the robot's).")
CASE_HELP = "The robot's case: C1 (state of the art), C2 (Eq. 13, the paper's study, the default), C3 (Eq. 14, needs --i1 --i2)."


def _layout(puzzle: str, puzzles: Path | None):
    from hrcopt.errors import UnknownNameError
    from hrcopt.robot.board import BoardLayout
    from hrcopt.study.puzzles import load_puzzles

    found = load_puzzles(puzzles)
    if puzzle not in found:
        raise UnknownNameError(f"unknown puzzle {puzzle!r}; expected one of {', '.join(sorted(found))}")
    return BoardLayout.from_puzzle(found[puzzle]), found


def _calibration(path: Path | None):
    from hrcopt.robot.perception import CameraCalibration

    return None if path is None else CameraCalibration.load(path)


@board_app.command("print")
def board_print(
    puzzle: str = typer.Argument(..., help="The puzzle id, e.g. puzzle-2."),
    out: Path = typer.Option(..., "--out", help="The PDF to write (page 1 the board, page 2 the cube stickers)."),
    paper: str | None = typer.Option(None, "--paper", help="a4, letter or a3 (landscape; default: the smallest of A4, A3 that fits)."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Write the board sheet and the cube stickers at true scale (print at 100 %)."""
    from hrcopt.robot.board import write_board_pdf

    layout, _ = _layout(puzzle, puzzles)
    typer.echo(str(write_board_pdf(layout, output_file(out, "--out"), paper)))


@board_app.command("render")
def board_render(
    puzzle: str = typer.Argument(..., help="The puzzle id, e.g. puzzle-2."),
    out: Path = typer.Option(..., "--out", help="Directory for the images (001.png, ...) and truth.json (created if needed)."),
    human_actions: str = typer.Option("", "--human-actions", help="A session to render, e.g. b,g,g: the board before, after each "
                                                                 "human move and after each robot instruction (default: the empty board)."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3."),
    human_time: str = typer.Option("20,0,20", "--human-time", help="Accounted human durations g,w,b (s)."),
    robot_time: str = typer.Option("60,20,60", "--robot-time", help="Accounted robot durations g,w,c (s)."),
    views: int = typer.Option(1, "--views", help="Images of each board, each from another camera pose (e.g. 12 views of the empty "
                                                  "board for hrcopt robot calibrate)."),
    frames: int | None = typer.Option(None, "--frames", help="Consecutive frames of each view (one pose, fresh sensor noise): "
                                                             "a still board as the robot's camera sees it over its settle rule "
                                                             "(default: for a session, --human-actions, robot run's --min-frames, 3; else 1)."),
    noise: str = typer.Option("realistic", "--noise", help="realistic (blur, sensor noise, uneven light, occlusion) or none."),
    seed: int = typer.Option(0, "--seed", help="Seed of the camera poses, placements and noise."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Render what a camera sees of a session (the synthetic camera), with the truth beside."""
    import cv2
    import numpy as np

    from hrcopt.files import whole_folder
    from hrcopt.robot.files import write_json
    from hrcopt.robot.loop import scripted_session
    from hrcopt.robot.perception import MIN_FRAMES, PuzzleState
    from hrcopt.robot.synthetic import NO_NOISE, Noise, SyntheticCamera
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore

    if noise not in ("realistic", "none"):
        raise HrcoptError(f"--noise must be realistic or none, got {noise!r}")
    if not 1 <= views <= 1000:
        raise HrcoptError(f"--views must be in 1..1000, got {views}")
    layout, found = _layout(puzzle, puzzles)
    actions = [a.strip() for a in human_actions.split(",") if a.strip()]
    frames = (MIN_FRAMES if actions else 1) if frames is None else frames
    if not 1 <= frames <= 100:
        raise HrcoptError(f"--frames must be in 1..100, got {frames}")
    if actions:
        study = Study(StudyStore(":memory:"), found)
        setting = RobotSetting.build(study_case(case), human_time, robot_time, i1, i2)
        sid = study.create_participant(StudySettings(setting, robot_delay_s=0.0), [puzzle])["sessions"][0]["id"]
        boards = scripted_session(study, sid, actions)
    else:
        boards = [layout.puzzle.empty_board()]
    output_folder(out, "--out")
    camera = SyntheticCamera(layout)
    rng = np.random.default_rng(seed)
    truths = []
    with whole_folder(out) as new:
        k = 0
        for board in (b for b in boards for _ in range(views)):
            placements = camera.placements_for(board, rng)
            pose = camera.random_pose(rng, placements)
            images, truth = camera.still_frames(placements, pose, Noise.realistic(rng) if noise == "realistic" else NO_NOISE, rng,
                                                frames, PuzzleState.of_board(board))
            for image in images:
                k += 1
                path = new.path / f"{k:03d}.png"
                if not cv2.imwrite(str(path), image):
                    raise HrcoptError(f"cannot write {str(out / path.name)!r}")
                truths.append({"image": path.name, **truth.state.as_dict()})
                typer.echo(f"{out / path.name}  {truth.state.describe()}")
        write_json(new.path / "truth.json", truths)


@app.command()
def perceive(
    image: Path = typer.Argument(..., help="An image of the board (PNG, JPEG, ...)."),
    puzzle: str = typer.Option(..., "--puzzle", help="The puzzle on the board, e.g. puzzle-2."),
    previous: Path | None = typer.Option(None, "--previous", help="The state before (a file written with --json): also say the "
                                                                  "human's action (g, w, b, or not a legal move)."),
    calibration: Path | None = typer.Option(None, "--calibration", help=CALIBRATION_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the state as one JSON document."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """The puzzle's state in one image: which cube is in which slot, off the board, not seen, unsure."""
    from hrcopt.robot.files import read_image, read_json
    from hrcopt.robot.perception import Perceiver, PuzzleState, identify_action

    layout, _ = _layout(puzzle, puzzles)
    picture = read_image(image)
    state = Perceiver(layout, _calibration(calibration)).perceive(picture)
    action = None
    if previous is not None:
        before = PuzzleState.from_dict(read_json(previous, "state file"), layout.puzzle, str(previous))
        action = identify_action(before, state, layout.puzzle)
    if as_json:
        doc = state.as_dict()
        if action is not None:
            doc["human_action"] = {"action": action.action, "cube": action.cube, "slot": action.slot, "reason": action.reason}
        emit_json(doc)
        return
    typer.echo(f"{'exact' if state.exact else 'not exact'}: {state.describe()}")
    if action is not None:
        if action.legal:
            typer.echo(f"human action: {action.action}" + (f" ({action.cube} in {action.slot})" if action.cube else " (nothing changed)"))
        else:
            typer.echo(f"human action: {'not a legal move' if action.action == 'illegal' else 'unsure'}: {action.reason}")


def _open_camera(spec: str, nao_session=None):
    kind, _, where = spec.partition(":")
    if kind == "images" and where:
        from hrcopt.robot.camera import ImageFolderCamera

        return ImageFolderCamera(where)
    if kind == "opencv" and where:
        from hrcopt.robot.camera import OpenCVCamera

        return OpenCVCamera(where)
    if kind == "ros" and where:
        from hrcopt.robot.ros_node import ros_camera

        return ros_camera(where)
    if kind == "nao" and not where:
        if nao_session is None:
            raise HrcoptError("--camera nao needs --robot nao://HOST:PORT (the camera is the robot's)")
        from hrcopt.robot.nao import NaoCamera

        return NaoCamera(nao_session)
    raise HrcoptError(f"--camera must be images:DIR, opencv:DEVICE, ros:TOPIC, nao or mujoco:SCENE.xml, got {spec!r}")


def _nao_robot(robot: str, board_in_robot: str | None, posture: str | None, head_pitch: str | None, rest: bool = True):
    """The Nao backend from the command line's options (None: :class:`NaoPose`'s default)."""
    from hrcopt.robot.nao import DEFAULT_BOARD_IN_ROBOT, NaoPose, NaoRobot, connect, parse_board_in_robot

    given: dict = {"rest": rest}
    if posture is not None:
        given["posture"] = None if posture == "none" else posture
    if head_pitch is not None:
        try:
            given["head_pitch_rad"] = None if head_pitch == "none" else float(head_pitch)
        except ValueError:
            raise HrcoptError(f"--head-pitch must be an angle in radians (down positive) or none, got {head_pitch!r}") from None
    pose = NaoPose(**given)
    board = parse_board_in_robot(board_in_robot if board_in_robot is not None else DEFAULT_BOARD_IN_ROBOT)
    return NaoRobot(connect(robot), board, pose=pose)


def _wait_for_enter(limit: float) -> bool:
    """True when the human pressed Enter within ``limit`` seconds (the end of their turn)."""
    import select

    typer.echo(f"Your turn: move one cube (or pass), then press Enter ({limit:g} s).")
    ready, _, _ = select.select([sys.stdin], [], [], limit)
    if ready and sys.stdin.readline() == "":
        raise HrcoptError("the input ended; the session stays open")
    return bool(ready)


@robot_app.command("run")
def robot_run(
    robot: str = typer.Option("console", "--robot", help="console (print what the robot would do), nao://HOST:9559, or sim "
                                                        "(the simulated lab's robot, with --camera mujoco:)."),
    camera: str | None = typer.Option(None, "--camera", help="The puzzle's board through a camera: images:DIR (one image per "
                                                             "capture, name order), opencv:DEVICE, ros:TOPIC, nao (the Nao's "
                                                             "top camera), or mujoco:SCENE.xml[#CAMERA] (a camera of the "
                                                             "simulated lab: hrcopt lab scene)."),
    script: str | None = typer.Option(None, "--participant", help="With --robot sim: the simulated participant's actions, "
                                                                       "one per turn, e.g. b,g,g (g good, w pass, b bad)."),
    seed: int = typer.Option(0, "--seed", help="With --robot sim: seed of where the participant sets each cube down."),
    source: str | None = typer.Option(None, "--source", help="What the human did: json:FILE or json:- (stdin) of JSON lines "
                                                             "({\"action\": NAME}, {\"state\": {...}} (a task), {\"cube\": C, "
                                                             "\"slot\": S} (the puzzle), {\"timed_out\": true}; \"duration_s\": "
                                                             "S), or typed (the experimenter types each turn's action)."),
    scenario: Path | None = typer.Option(None, "--scenario", help="A scenario file with a [task] table: the session plays its task "
                                                                  "(with --source)."),
    metrics: str | None = typer.Option(None, "--metrics", help="The robot's metric set for --scenario (default: the file's)."),
    puzzle: str = typer.Option("puzzle-2", "--puzzle", help="The puzzle on the board."),
    case: str | None = typer.Option(None, "--case", help=CASE_HELP),
    i1: float | None = typer.Option(None, "--i1", help=I1_HELP + " For C3."),
    i2: float | None = typer.Option(None, "--i2", help=I2_HELP + " For C3."),
    human_time: str = typer.Option("20,0,20", "--human-time", help="Accounted human durations g,w,b (s)."),
    robot_time: str = typer.Option("60,20,60", "--robot-time", help="Accounted robot durations g,w,c (s)."),
    turn_limit: float = typer.Option(20.0, "--turn-limit", help="Seconds per human turn (Enter ends it sooner)."),
    db: Path = typer.Option(Path("study.sqlite"), "--db", help="The study's SQLite file (created if missing)."),
    session: str | None = typer.Option(None, "--session", help="Resume this open session of --db (its own settings apply)."),
    calibration: Path | None = typer.Option(None, "--calibration", help=CALIBRATION_HELP),
    board_in_robot: str | None = typer.Option(None, "--board-in-robot", help=BOARD_IN_ROBOT_HELP),
    posture: str | None = typer.Option(None, "--posture", help=POSTURE_HELP),
    head_pitch: str | None = typer.Option(None, "--head-pitch", help="Nao: the head's pitch (rad, down positive, -0.672..0.5149) "
                                                                    "that lets the top camera see the board (default 0.5), or "
                                                                    "none (keep the robot's)."),
    rest: bool = typer.Option(True, "--rest/--no-rest", help="Nao: rest (crouch, stiffness off) at the end, also after an error."),
    turn_end: str = typer.Option("auto", "--turn-end", help="How the human's turn ends: enter (Enter, or the turn limit), limit "
                                                           "(the whole turn limit), now (no wait: recorded images); auto: now for "
                                                           "images:, else enter."),
    settle: float | None = typer.Option(None, "--settle", help="Seconds over which the board must be seen the same, exact, in "
                                                               "consecutive frames before the robot decides on it (default 1; a "
                                                               "hand moving over it, a cube carried across it, never settles)."),
    min_frames: int | None = typer.Option(None, "--min-frames", help="Consecutive frames (0.5 s apart) in which the board must be "
                                                                     "seen the same before the robot decides on it (default 3)."),
    as_json: bool = typer.Option(False, "--json", help="Print each decision as one JSON line (the robot's words go to stderr)."),
    record: Path | None = typer.Option(None, "--record", help="Record the session as MCAP (ROS 2 messages): the frames perceived "
                                                              "on, the boards, the decisions, what the robot said and pointed at, "
                                                              "the turns (hrcopt robot replay plays it again)."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Play a session with a robot: learn what the human did (a camera on the puzzle's board, or JSON lines), decide, speak
    and point; every turn is recorded."""
    import time

    from hrcopt.robot.loop import ConsoleRobot, Robot, RobotLoop
    from hrcopt.robot.perception import MIN_FRAMES, SETTLE_S, settle_parameters
    from hrcopt.robot.recording import SessionRecorder
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore
    from hrcopt.study.plays import PuzzlePlay, TaskSetting

    if (camera is None) == (source is None):
        raise HrcoptError("give either --camera (the puzzle's board) or --source json:FILE or typed (what the human did), not both"
                          if camera is not None else "give --camera (the puzzle's board) or --source json:FILE or typed (what the "
                                                     "human did)")
    if source is not None and not (source.startswith("json:") and len(source) > 5) and source != "typed":
        raise HrcoptError(f"--source must be json:FILE, json:- (stdin) or typed, got {source!r}")
    if scenario is not None and source is None:
        raise HrcoptError("--scenario plays a task without a camera: give what the human did with --source json:FILE or typed")
    if metrics is not None and scenario is None:
        raise HrcoptError("--metrics chooses the metric set of a --scenario's task; the puzzle's robot takes --case")
    if source is not None and (settle is not None or min_frames is not None):
        raise HrcoptError("--settle and --min-frames are the camera's settle rule: give them with --camera")
    settle_s, frames = settle_parameters(SETTLE_S if settle is None else settle, MIN_FRAMES if min_frames is None else min_frames,
                                         ("--settle", "--min-frames"))
    simulated = camera is not None and camera.startswith("mujoco:")
    if simulated != (robot == "sim"):
        raise HrcoptError("--robot sim plays in the simulated lab: give its camera, --camera mujoco:SCENE.xml" if robot == "sim" else
                          "--camera mujoco: is the simulated lab's camera: its robot is --robot sim")
    if simulated and script is None:
        raise HrcoptError("--robot sim needs the simulated participant's actions, e.g. --participant b,g,g")
    if simulated and session is not None:
        raise HrcoptError("--robot sim plays a new session whole, in a new scene: --session resumes a real one")
    if script is not None and not simulated:
        raise HrcoptError("--participant is the simulated lab's participant: give --robot sim --camera mujoco:SCENE.xml")
    recorder = None if record is None else SessionRecorder(output_file(record, "--record"))
    if turn_end not in ("auto", "enter", "limit", "now"):
        raise HrcoptError(f"--turn-end must be auto, enter, limit or now, got {turn_end!r}")
    offline = camera is None or camera.startswith("images:")
    if turn_end == "auto":
        turn_end = "now" if offline else "enter"
    task_name = None
    if scenario is not None:
        from hrcopt.scenario import load_scenario

        loaded = load_scenario(scenario)
        if not loaded.multi_turn:
            raise HrcoptError(f"{scenario}: the robot loop plays a task over iterations: expected a [task] table")
        task_name, metrics = loaded.name, metrics or loaded.metrics
    nao_session, nao = None, None
    if not robot.startswith("nao://") and (given := [name for name, value in [("--board-in-robot", board_in_robot),
                                                                              ("--posture", posture), ("--head-pitch", head_pitch),
                                                                              ("--no-rest", None if rest else True)]
                                             if value is not None]):
        raise HrcoptError(f"{', '.join(given)}: for a Nao (--robot nao://HOST:PORT), got --robot {robot!r}")
    agent: Robot  # --robot sim: the simulation's, built with its scene below
    if robot == "console":
        agent = ConsoleRobot(sys.stderr if as_json else None)
    elif robot.startswith("nao://"):
        agent = nao = _nao_robot(robot, board_in_robot, posture, head_pitch, rest)
        nao_session = nao.session
    elif not simulated:
        raise HrcoptError(f"--robot must be console, nao://HOST:PORT or sim, got {robot!r}")
    if source == "typed":
        from hrcopt.robot.sources import TypedSource

        seen = TypedSource()
    elif source is not None:
        from hrcopt.robot.sources import JsonSource

        seen = JsonSource.open(source[len("json:"):])
    elif not simulated:
        images = _open_camera(camera, nao_session)  # type: ignore[arg-type]
    _, found = _layout(puzzle, puzzles)
    if session is not None and not db.is_file():
        raise HrcoptError(f"no study database at {str(db)!r} to resume session {session} from")
    if simulated:
        from hrcopt.lab.session import parse_camera
        from hrcopt.lab.simulation import LabSimulation

        scene, scene_camera = parse_camera(camera[len("mujoco:"):])  # type: ignore[index]
        simulation = LabSimulation(scene, found[puzzle])
    study = Study(StudyStore(str(db)), found, clock=simulation.clock) if simulated else Study(StudyStore(str(db)), found)
    if session is None and task_name is not None:
        participant = study.create_participant(StudySettings(TaskSetting(task_name, metrics), turn_limit, 0.0), sessions=1)
        session = participant["sessions"][0]["id"]
    elif session is None:
        setting = RobotSetting.build(study_case(case), human_time, robot_time, i1, i2)
        session = study.create_participant(StudySettings(setting, turn_limit, 0.0), [puzzle])["sessions"][0]["id"]
    row = study.session_row(session)
    if source is None:
        from hrcopt.robot.board import BoardLayout
        from hrcopt.robot.perception import Perceiver
        from hrcopt.robot.sources import BoardCamera
        from hrcopt.study.simulate import SimulatedClock

        waits = {"now": lambda _limit: True, "enter": _wait_for_enter, "limit": lambda limit: time.sleep(limit) or False}
        if not isinstance(study.play_of(row), PuzzlePlay):
            raise HrcoptError(f"session {session} plays task {row['task']!r}, which has no board for a camera: give --source "
                              "json:FILE or typed")
        layout = BoardLayout.from_puzzle(study.puzzle_of(row))
        perceiver = Perceiver(layout, _calibration(calibration))
        if simulated:
            import numpy as np

            from hrcopt.lab.participant import ScriptedParticipant
            from hrcopt.lab.robot import SimRobot
            from hrcopt.lab.session import simulated_board

            durations = study.setting_of(row).durations
            agent = SimRobot(simulation, durations, sys.stderr if as_json else None)
            player = ScriptedParticipant(simulation, [a.strip() for a in script.split(",") if a.strip()],  # type: ignore[union-attr]
                                         durations, np.random.default_rng(seed))
            seen = simulated_board(simulation.camera(scene_camera), perceiver, player, settle_s, frames)
        else:
            recorded_time = SimulatedClock()  # recorded images: one per capture, as far apart as the pauses between them
            seen = BoardCamera(images, perceiver, waits[turn_end], pause=recorded_time.advance if offline else time.sleep,
                               clock=recorded_time if offline else time.time, settle_s=settle_s, min_frames=frames)
    try:
        loop = RobotLoop(study, session, seen, agent, recorder=recorder)
        if nao is not None:
            nao.wake()
        play = loop.play
        task = play.puzzle if isinstance(play, PuzzlePlay) else None
        if not as_json:
            what = f"{task.name} ({task.size} cubes)" if task is not None else f"task {play.name}"
            typer.echo(f"session {session} of {db}: {what}, {'case' if task is not None else 'metric set'} {row['case_name']}")

        def show(decision) -> None:
            if as_json:
                typer.echo(json.dumps(decision.as_dict(), allow_nan=False))
                return
            if task is not None:
                move = "pass" if decision.human_action == "w" else f"{decision.human_cube} in {decision.human_slot}"
                human = f"human {decision.human_action} ({move})"
            else:
                human = f"{play.human.name} {decision.human_action}"
            robot_part = (f"robot {decision.robot_action}" if task is not None else f"{play.robot.name} {decision.robot_action}") \
                if decision.robot_action else "complete"
            typer.echo(f"turn {decision.turn}: {human} -> {robot_part}; "
                       f"iteration {decision.iteration_time_s:g} s, task {decision.task_time_s:g} s")

        loop.run(on_decision=show)
        if source is not None and source not in ("typed", "json:-") and (left := seen.unread()):
            typer.echo(f"{seen.name}: the session is finished; {left} line{'s' if left > 1 else ''} after line {seen.line} "
                       "not played", err=True)
    finally:
        try:
            seen.close()
        finally:
            agent.close()  # a Nao rests, also after an error or Ctrl-C
    if as_json:
        return
    turns = study.store.turns(session)
    total = study.state(session)["task_time_s"]
    if task is None:
        typer.echo(f"\nTask complete in {len(turns)} turns, task time {total:g} s.")
        return
    from hrcopt.report.study import table3_markdown
    from hrcopt.study.analysis import compare_session

    typer.echo(f"\nPuzzle complete in {len(turns)} turns, task time {total:g} s.\n")
    typer.echo(table3_markdown(compare_session(study.store.session(session), turns)), nl=False)  # it ends its last line


@robot_app.command("replay")
def robot_replay(
    recording: Path = typer.Argument(..., help="A session recorded with hrcopt robot run --record (or the ROS nodes' record)."),
    scenario: Path | None = typer.Option(None, "--scenario", help="The scenario file of a recorded session of its task."),
    as_json: bool = typer.Option(False, "--json", help="Print the recorded and replayed decisions and the differences as JSON."),
) -> None:
    """Play a recorded session again through perception and the decision path; exit 1 when a decision differs."""
    from hrcopt.robot.recording import read_recording, replay

    if scenario is not None:
        from hrcopt.scenario import load_scenario

        load_scenario(scenario)
    result = replay(read_recording(recording))
    if as_json:
        emit_json({"same": result.same, "recorded": result.recorded, "replayed": result.replayed,
                   "differences": result.differences, "stopped": result.stopped})
    else:
        for line in result.differences:
            typer.echo(f"differs: {line}")
        typer.echo(f"{recording}: {len(result.replayed)} of {len(result.recorded)} decisions replayed, "
                   + ("every one the same" if result.same else
                      f"{len(result.differences)} difference{'s' if len(result.differences) > 1 else ''}"))
    if not result.same:
        raise typer.Exit(1)


@robot_app.command("calibrate")
def robot_calibrate(
    camera: str = typer.Option(..., "--camera", help="images:DIR of views of the printed board (all four board markers in each, "
                                                     "from different tilts), or opencv:DEVICE / ros:TOPIC / nao (with --robot) "
                                                     "(press Enter per view)."),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_NAO_HELP),
    puzzle: str = typer.Option("puzzle-2", "--puzzle", help="The printed board in the views."),
    out: Path = typer.Option(..., "--out", help="The calibration file to write (JSON)."),
    views: int = typer.Option(12, "--views", help="Views to take from a live camera."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """The camera's intrinsics (camera matrix, distortion) from views of the printed board."""
    from hrcopt.robot.perception import calibrate_camera

    layout, _ = _layout(puzzle, puzzles)
    nao_session = None
    if robot is not None:
        from hrcopt.robot.nao import connect

        if camera != "nao":
            raise HrcoptError(f"--robot gives the camera of --camera nao, got --camera {camera!r}")
        nao_session = connect(robot)
    source = _open_camera(camera, nao_session)
    images = []
    try:
        if camera.startswith("images:"):
            images = [source.capture() for _ in range(source.remaining)]
        else:
            for k in range(views):
                typer.echo(f"view {k + 1} of {views}: hold the board at a new tilt, press Enter")
                if sys.stdin.readline() == "":
                    break
                images.append(source.capture())
    finally:
        source.close()
    result = calibrate_camera(images, layout)
    result.save(output_file(out, "--out"))
    k = result.camera_matrix
    typer.echo(f"{out}: focal length {k[0, 0]:.1f} x {k[1, 1]:.1f} px, principal point ({k[0, 2]:.1f}, {k[1, 2]:.1f}), "
               f"RMS {result.rms_px:.2f} px over {len(images)} views")


@robot_app.command("check-pointing")
def robot_check_pointing(
    robot: str = typer.Option(..., "--robot", help="The Nao: nao://HOST:9559."),
    board_in_robot: str | None = typer.Option(None, "--board-in-robot", help=BOARD_IN_ROBOT_HELP),
    out: Path | None = typer.Option(None, "--out", help="Write the transform the check ends with (JSON, for --board-in-robot)."),
    yes: bool = typer.Option(False, "--yes", help="Point at each marker once and ask nothing (a non-interactive check)."),
    posture: str | None = typer.Option(None, "--posture", help=POSTURE_HELP),
    puzzle: str = typer.Option("puzzle-2", "--puzzle", help="The printed board on the table."),
    puzzles: Path | None = typer.Option(None, "--puzzles", help=PUZZLES_HELP),
) -> None:
    """Point at the four board markers in turn; the experimenter confirms each or says where it is, and the board's place
    in the robot's frame is fitted again from the answers until every marker is confirmed."""
    from hrcopt.robot.board import BOARD_MARKER_IDS
    from hrcopt.robot.nao import fit_board_in_robot

    layout, _ = _layout(puzzle, puzzles)
    markers = list(zip(BOARD_MARKER_IDS, layout.board_marker_centres))
    out_file = None if out is None else output_file(out, "--out")
    agent = _nao_robot(robot, board_in_robot, posture, "none")
    try:
        agent.wake()
        while True:
            board, found = agent.board, []
            for marker_id, (mx, my) in markers:
                position = board.to_robot(mx, my, 0.0)
                agent.point_at(position)
                agent.say(f"Board marker {marker_id}.")
                where = ", ".join(f"{v:.3f}" for v in position)
                if yes:
                    typer.echo(f"marker {marker_id}: pointed at ({where}) m")
                    found.append(position)
                    continue
                found.append(_marker_answer(marker_id, where, position))
            if found == [board.to_robot(mx, my, 0.0) for _, (mx, my) in markers]:
                break
            agent.board = fit_board_in_robot([c for _, c in markers], found)
            b = agent.board
            typer.echo(f"corrected: --board-in-robot {b.x_m:.4f},{b.y_m:.4f},{b.z_m:.4f},{b.yaw_deg:.2f}; pointing again")
    finally:
        agent.close()
    b = agent.board
    typer.echo(f"every marker confirmed: --board-in-robot {b.x_m:.4f},{b.y_m:.4f},{b.z_m:.4f},{b.yaw_deg:.2f}")
    if out_file is not None:
        typer.echo(str(b.save(out_file)))


def _marker_answer(marker_id: int, where: str, position: list[float]) -> list[float]:
    """Where board marker ``marker_id``'s centre is (m, the robot's frame), as the experimenter
    answers: Enter (or y) when the arm points at it, else its x,y,z measured; asked again until
    it is one of these."""
    while True:
        typer.echo(f"marker {marker_id}: the arm points at ({where}) m; Enter if that is the marker's centre, "
                   "else its centre as x,y,z (m):")
        line = sys.stdin.readline()
        if line == "":
            raise HrcoptError("the input ended before every marker was confirmed; nothing written")
        text = line.strip()
        if text in ("", "y", "yes"):
            return position
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if len(values) == 3 and all(math.isfinite(v) for v in values):
            return values
        typer.echo(f"expected Enter, y, or the marker's centre as x,y,z in metres, got {text!r}")

"""The Nao backend against a real local qi session (LibQi) that registers stand-in services under
NAOqi's names (ALTextToSpeech, ALTracker, ALVideoDevice, ALMotion, ALRobotPosture,
ALAutonomousLife): the whole loop of Fig. S1 runs through them, and the calls and their
arguments are checked; then ``hrcopt robot run --robot nao://`` does the same from the command
line, ``hrcopt robot calibrate`` calibrates the Nao's camera, and ``hrcopt robot check-pointing``
points at the board markers and corrects the board's place."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

qi = pytest.importorskip("qi", reason="the Nao backend needs qi (NAOqi's Python bindings): pip install -e '.[robot]'")

from hrcopt.robot.synthetic import CameraPose, Noise  # noqa: E402
from hrcopt.robot.loop import RobotLoop, scripted_session  # noqa: E402
from hrcopt.robot.nao import (DEFAULT_BOARD_IN_ROBOT, FRAME_ROBOT, BoardInRobot, NaoCamera, NaoError, NaoPose,  # noqa: E402
                              NaoRobot, connect, fit_board_in_robot, parse_address, parse_board_in_robot)
from hrcopt.robot.perception import MIN_FRAMES, Perceiver, PuzzleState  # noqa: E402
from hrcopt.robot.sources import BoardCamera  # noqa: E402
from hrcopt.study.simulate import SimulatedClock  # noqa: E402
from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore  # noqa: E402
from tests.conftest import cli_process, run_cli  # noqa: E402

from .conftest import PUZZLES  # noqa: E402


class TextToSpeech:
    def __init__(self, log):
        self.said, self.log = [], log

    @qi.bind(qi.Void, [qi.String])
    def say(self, text):
        self.said.append(text)
        self.log.append(("say", text))


class Motion:
    def __init__(self, log):
        self.log = log

    @qi.bind(qi.Void, [])
    def wakeUp(self):  # noqa: N802
        self.log.append(("wakeUp",))

    @qi.bind(qi.Void, [qi.String, qi.Float, qi.Float])
    def angleInterpolationWithSpeed(self, names, angles, speed):  # noqa: N802
        self.log.append(("angleInterpolationWithSpeed", names, round(angles, 6), round(speed, 6)))

    @qi.bind(qi.Void, [])
    def rest(self):
        self.log.append(("rest",))


class RobotPosture:
    def __init__(self, log):
        self.log, self.reachable = log, True

    @qi.bind(qi.Bool, [qi.String, qi.Float])
    def goToPosture(self, name, speed):  # noqa: N802
        self.log.append(("goToPosture", name, round(speed, 6)))
        return self.reachable


class AutonomousLife:
    def __init__(self, log):
        self.log, self.state = log, "solitary"

    @qi.bind(qi.String, [])
    def getState(self):  # noqa: N802
        return self.state

    @qi.bind(qi.Void, [qi.String])
    def setState(self, state):  # noqa: N802
        self.state = state
        self.log.append(("setState", state))


class Tracker:
    def __init__(self, log):
        self.calls, self.log = [], log

    @qi.bind(qi.Void, [qi.String, qi.List(qi.Float), qi.Int32, qi.Float])
    def pointAt(self, effector, position, frame, max_speed):  # noqa: N802 (NAOqi's name)
        self.calls.append((effector, list(position), frame, max_speed))
        self.log.append(("pointAt", effector))


#: NAOqi's ALImage: width, height, layers, colour space, seconds, microseconds, the pixels
#: (a raw buffer), the camera id (qi.Struct of this wheel cannot build it: set the signature)
AL_IMAGE = qi.List(qi.Int32)
AL_IMAGE.signature = "(iiiiiiri)"


class VideoDevice:
    """Gives the rendered images one per getImageRemote, in NAOqi's ALImage layout."""

    def __init__(self, images):
        self.images, self.position, self.subscribed = images, 0, []

    @qi.bind(qi.String, [qi.String, qi.Int32, qi.Int32, qi.Int32, qi.Int32])
    def subscribeCamera(self, name, camera, resolution, colour_space, fps):  # noqa: N802
        self.subscribed.append((name, camera, resolution, colour_space, fps))
        return f"{name}_0"

    @qi.bind(AL_IMAGE, [qi.String])
    def getImageRemote(self, handle):  # noqa: N802
        image = self.images[min(self.position, len(self.images) - 1)]
        self.position += 1
        h, w = image.shape[:2]
        return [w, h, 3, 13, 0, 0, image.tobytes(), 0]

    @qi.bind(qi.Bool, [qi.String])
    def unsubscribe(self, handle):
        self.subscribed.append(("unsubscribe", handle))
        return True


@pytest.fixture
def nao(cameras):
    """A local NAOqi stand-in on 127.0.0.1 (a free port), with the session b, g, g of puzzle two
    rendered for its camera (C1: the robot corrects, then places the second cube)."""
    study = Study(StudyStore(":memory:"), PUZZLES)
    sid = study.create_participant(StudySettings(RobotSetting.build("C1"), robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    boards = scripted_session(study, sid, "bg")
    camera, rng = cameras["puzzle-2"], np.random.default_rng(2)
    images = []
    for board in boards:
        placements = camera.placements_for(board, rng)
        images += camera.still_frames(placements, camera.random_pose(rng, placements), Noise.realistic(rng), rng, MIN_FRAMES,
                                      PuzzleState.of_board(board))[0]
    server = qi.Session()
    server.listenStandalone("tcp://127.0.0.1:0")
    log: list[tuple] = []  # the body's calls, speech and pointing, in the order the robot got them
    services = {"ALTextToSpeech": TextToSpeech(log), "ALTracker": Tracker(log), "ALVideoDevice": VideoDevice(images),
                "ALMotion": Motion(log), "ALRobotPosture": RobotPosture(log), "ALAutonomousLife": AutonomousLife(log)}
    for name, service in services.items():
        server.registerService(name, service)
    url = "nao://" + server.endpoints()[0][len("tcp://"):]
    services["log"] = log
    yield url, services
    server.close()


def test_the_loop_speaks_and_points_through_naoqi(nao, layouts):
    url, services = nao
    board = BoardInRobot(0.15, 0.12, -0.05, -90.0)
    session = connect(url)
    study = Study(StudyStore(":memory:"), PUZZLES)
    sid = study.create_participant(StudySettings(RobotSetting.build("C1"), robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    camera = NaoCamera(session)
    clock = SimulatedClock()
    source = BoardCamera(camera, Perceiver(layouts["puzzle-2"]), lambda limit: True, pause=clock.advance, clock=clock)
    decisions = RobotLoop(study, sid, source, NaoRobot(session, board)).run()
    source.close()
    session.close()
    assert [(d.human_action, d.robot_action) for d in decisions] == [("b", "c"), ("g", "g")]
    assert study.state(sid)["task_time_s"] == 160  # Table 3, C1
    assert services["ALTextToSpeech"].said == ["Take the orange cube off slot B.", "Put the blue cube in slot B.",
                                               "The puzzle is complete."]
    calls = services["ALTracker"].calls
    # c: the wrong cube's slot, at the cubes' top; g: the blue cube where it lies, then slot B
    assert len(calls) == 3 and all(c[2] == FRAME_ROBOT and c[3] == 0.5 for c in calls)
    assert [c[0] for c in calls] == ["LArm" if c[1][1] > 0 else "RArm" for c in calls]  # the arm on the target's side
    slot_b = board.to_robot(145, 70, 40)
    assert calls[0][1] == pytest.approx(slot_b, abs=1e-6)
    assert calls[2][1] == pytest.approx(board.to_robot(145, 70, 0), abs=1e-6)
    blue = calls[1][1]  # blue stood beside the sheet, in front of it (y < 0 on the board)
    assert blue[2] == pytest.approx(-0.05 + 0.04) and blue[0] < 0.15  # board y < 0: nearer the robot than marker 0
    assert math.dist(blue[:2], board.to_robot(145, 70, 0)[:2]) > 0.08
    assert services["ALVideoDevice"].subscribed[0] == ("hrcopt", 0, 2, 13, 5)
    assert services["ALVideoDevice"].subscribed[-1] == ("unsubscribe", "hrcopt_0")


def test_a_task_without_a_camera_speaks_through_naoqi_and_points_at_nothing(nao, tmp_path):
    """The handover line from JSON lines, with a Nao as the cobot's voice: the same backend says
    each answer in the words of the action's description; with no board there is nothing to
    point at."""
    url, services = nao
    lines = tmp_path / "worker.jsonl"
    lines.write_text('{"action": "fasten"}\n{"action": "drop"}\n{"action": "fasten"}\n{"timed_out": true}\n')
    handover = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"
    result = run_cli("robot", "run", "--robot", url, "--scenario", str(handover), "--source", f"json:{lines}",
                     "--db", str(tmp_path / "study.sqlite"))
    assert result.returncode == 0, result.stderr
    assert "Task complete in 4 turns, task time 70 s." in result.stdout
    assert services["ALTextToSpeech"].said == ["I wait.", "I realign the dropped part.", "I wait.", "I fasten the next part.",
                                               "The task is complete."]
    assert services["ALTracker"].calls == [] and services["ALVideoDevice"].subscribed == []
    # Autonomous Life off, awake, standing, the head down to the board, before the first answer;
    # at rest after the last
    assert services["log"][:4] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Stand", 0.5),
                                   ("angleInterpolationWithSpeed", "HeadPitch", 0.5, 0.5)]
    assert services["log"][4] == ("say", "I wait.") and services["log"][-1] == ("rest",)
    assert services["log"].count(("rest",)) == 1


def test_the_nao_rests_after_a_session_that_stops_on_an_error(nao, tmp_path):
    """A line the loop cannot use stops the session (it stays open): the robot still rests;
    the posture and the head pitch are the command line's."""
    url, services = nao
    lines = tmp_path / "worker.jsonl"
    lines.write_text('{"action": "fasten"}\nfasten\n')
    handover = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"
    result = run_cli("robot", "run", "--robot", url, "--scenario", str(handover), "--source", f"json:{lines}",
                     "--db", str(tmp_path / "study.sqlite"), "--posture", "Crouch", "--head-pitch", "-0.2")
    assert result.returncode != 0 and "line 2" in result.stderr
    assert services["log"][:4] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Crouch", 0.5),
                                   ("angleInterpolationWithSpeed", "HeadPitch", -0.2, 0.5)]
    assert services["log"][-2:] == [("say", "I wait."), ("rest",)]



def test_ctrl_c_during_a_session_rests_the_nao(nao, tmp_path):
    """Ctrl-C while the human's turn runs (the robot awake, its head down to the board): the
    command stops and the robot rests."""
    url, services = nao
    # with faulthandler: a command still running a minute after Ctrl-C is stopped with SIGABRT,
    # which prints where each of its threads was (the failure then says where it hung)
    process = cli_process("robot", "run", "--robot", url, "--camera", "nao", "--case", "C1", "--db", str(tmp_path / "study.sqlite"),
                          "--turn-end", "limit", "--turn-limit", "60", env={**os.environ, "PYTHONFAULTHANDLER": "1"})
    deadline = time.monotonic() + 60
    while services["ALVideoDevice"].position == 0 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)  # until the first look at the board: the turn's wait has begun
    assert services["ALVideoDevice"].position > 0, process.communicate()[1]
    process.send_signal(signal.SIGINT)
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)
        _, err = process.communicate(timeout=30)
        pytest.fail(f"the command did not stop within 60 s of Ctrl-C; the robot got {services['log']}; where it was:\n{err}")
    assert process.returncode == 130 and err.strip().endswith("hrcopt: interrupted"), err
    assert services["log"][:4] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Stand", 0.5),
                                   ("angleInterpolationWithSpeed", "HeadPitch", 0.5, 0.5)]
    assert services["log"][-1] == ("rest",) and services["log"].count(("rest",)) == 1

def test_the_body_settings_can_keep_the_robot_as_it_is(nao, tmp_path):
    url, services = nao
    lines = tmp_path / "worker.jsonl"
    lines.write_text('{"action": "fasten"}\n{"action": "drop"}\n{"action": "fasten"}\n{"timed_out": true}\n')
    handover = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"
    result = run_cli("robot", "run", "--robot", url, "--scenario", str(handover), "--source", f"json:{lines}",
                     "--db", str(tmp_path / "study.sqlite"), "--posture", "none", "--head-pitch", "none", "--no-rest")
    assert result.returncode == 0, result.stderr
    assert [c for c in services["log"] if c[0] != "say"] == [("setState", "disabled"), ("wakeUp",)]
    result = run_cli("robot", "run", "--robot", url, "--scenario", str(handover), "--source", f"json:{lines}",
                     "--db", str(tmp_path / "other.sqlite"), "--head-pitch", "down")
    assert result.returncode != 0 and "--head-pitch must be an angle in radians (down positive) or none, got 'down'" in result.stderr


def test_a_posture_the_robot_cannot_reach_is_an_error_and_the_robot_rests(nao):
    url, services = nao
    services["ALRobotPosture"].reachable = False  # e.g. the robot is held, or lies on its back
    session = connect(url)
    robot = NaoRobot(session, parse_board_in_robot(DEFAULT_BOARD_IN_ROBOT), pose=NaoPose("Sit"))
    with pytest.raises(NaoError, match="could not reach the posture 'Sit'"):
        robot.wake()
    robot.close()
    session.close()
    assert services["log"] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Sit", 0.5), ("rest",)]


@pytest.mark.slow
def test_hrcopt_robot_run_on_a_nao(nao, tmp_path):
    """The command line with a live camera: the robot waits (5 s) for each instruction to be
    carried out, as on a real Nao."""
    url, services = nao
    result = run_cli("robot", "run", "--robot", url, "--camera", "nao", "--case", "C1", "--db", str(tmp_path / "study.sqlite"),
                     "--board-in-robot", "0.15,0.12,-0.05,-90", "--turn-end", "now")
    assert result.returncode == 0, result.stderr
    assert "Puzzle complete in 2 turns, task time 160 s." in result.stdout
    assert services["ALTextToSpeech"].said[:2] == ["Take the orange cube off slot B.", "Put the blue cube in slot B."]
    assert len(services["ALTracker"].calls) == 3
    assert services["log"][:4] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Stand", 0.5),
                                   ("angleInterpolationWithSpeed", "HeadPitch", 0.5, 0.5)]
    assert services["log"][-1] == ("rest",)


def test_bad_nao_settings_are_refused():
    assert parse_address("nao://192.0.2.1") == "tcp://192.0.2.1:9559"
    assert parse_address("nao://nao.local:9560") == "tcp://nao.local:9560"
    with pytest.raises(NaoError, match="nao://HOST:PORT"):
        parse_address("tcp://nao.local:9559")
    with pytest.raises(NaoError, match="port in 1..65535"):
        parse_address("nao://nao.local:99999")
    with pytest.raises(NaoError, match="--board-in-robot must be x,y,z"):
        parse_board_in_robot("0.1,0.2")
    with pytest.raises(NaoError, match="cannot reach NAOqi"):
        connect("nao://127.0.0.1:1")
    with pytest.raises(NaoError, match=r"HeadPitch range -0.672..0.5149 rad \(down positive\), got 0.6"):
        NaoPose(head_pitch_rad=0.6)
    with pytest.raises(NaoError, match="the posture must be one of Stand, StandInit, StandZero, Crouch, Sit, SitRelax"):
        NaoPose(posture="LyingBack")
    with pytest.raises(NaoError, match=r"posture speed must be a fraction of the joints' speed in \(0, 1\], got 0"):
        NaoPose(speed=0)


@pytest.mark.slow
def test_the_nao_camera_is_calibrated_from_views_through_naoqi(nao, cameras, tmp_path):
    """``hrcopt robot calibrate --robot nao://... --camera nao``: a view taken through
    ALVideoDevice per Enter; the synthetic camera's focal length (545 px) comes back within the
    few per cent that ArUco's corners of blurred markers take."""
    url, services = nao
    camera, rng = cameras["puzzle-2"], np.random.default_rng(3)
    poses = [(35, 0), (35, 90), (35, 180), (35, 270), (20, 45)]
    services["ALVideoDevice"].images = [camera.render({}, CameraPose.looking_at((115, 70), 480, tilt, azimuth),
                                                      Noise(blur_px=0.5, read_noise=2), rng)[0] for tilt, azimuth in poses]
    out = tmp_path / "nao-top.json"
    result = run_cli("robot", "calibrate", "--robot", url, "--camera", "nao", "--views", "5", "--out", str(out),
                     input="\n" * 5)
    assert result.returncode == 0, result.stderr
    assert services["ALVideoDevice"].position == 5 and services["ALVideoDevice"].subscribed[-1] == ("unsubscribe", "hrcopt_0")
    matrix = np.array(json.loads(out.read_text())["camera_matrix"])
    assert matrix[0, 0] == pytest.approx(camera.focal_px, rel=0.04)
    refused = run_cli("robot", "calibrate", "--robot", url, "--camera", "opencv:0", "--out", str(tmp_path / "x.json"))
    assert refused.returncode != 0 and "--robot gives the camera of --camera nao, got --camera 'opencv:0'" in refused.stderr


def _marker_targets(board, layouts):
    return [board.to_robot(x, y, 0.0) for x, y in layouts["puzzle-2"].board_marker_centres]


def test_check_pointing_points_at_the_four_board_markers(nao, layouts, tmp_path):
    """--yes: the arm points at markers 0, 1, 2, 3 of the board file, each where the default
    transform puts it, with the arm on its side; the file written reads back as that transform."""
    url, services = nao
    out = tmp_path / "board-in-robot.json"
    result = run_cli("robot", "check-pointing", "--robot", url, "--yes", "--out", str(out))
    assert result.returncode == 0, result.stderr
    default = parse_board_in_robot(DEFAULT_BOARD_IN_ROBOT)
    calls = services["ALTracker"].calls
    assert [c[1] for c in calls] == [pytest.approx(t, abs=1e-6) for t in _marker_targets(default, layouts)]
    # the picture of docs/robot.md: marker 0 at the robot's front right, 1 front left, 2 near left, 3 near right
    assert [c[0] for c in calls] == ["RArm", "LArm", "LArm", "RArm"]
    assert calls[0][1][0] > calls[3][1][0] and calls[1][1][0] > calls[2][1][0]
    assert services["ALTextToSpeech"].said == [f"Board marker {k}." for k in range(4)]
    assert services["log"][:3] == [("setState", "disabled"), ("wakeUp",), ("goToPosture", "Stand", 0.5)]
    assert services["log"][-1] == ("rest",)
    assert parse_board_in_robot(str(out)) == default


def test_check_pointing_fits_the_transform_the_experimenter_measures(nao, layouts, tmp_path):
    """The board lies 2 cm further and turned 4 degrees from what --board-in-robot says: the
    experimenter types each marker's true centre (one answer mistyped first, asked again); the
    fit recovers the true transform, the arm points at the true centres in the second round,
    and the experimenter confirms them."""
    url, services = nao
    given = BoardInRobot(0.60, -0.115, 0.0, 90.0)
    true = BoardInRobot(0.62, -0.105, 0.01, 94.0)
    measured = [",".join(f"{v:.6f}" for v in p) for p in _marker_targets(true, layouts)]
    answers = [measured[0], "left a bit", *measured[1:], "", "y", "", ""]
    out = tmp_path / "board-in-robot.json"
    result = run_cli("robot", "check-pointing", "--robot", url, "--board-in-robot", "0.60,-0.115,0,90", "--out", str(out),
                     input="\n".join(answers) + "\n")
    assert result.returncode == 0, result.stderr
    assert "expected Enter, y, or the marker's centre as x,y,z in metres, got 'left a bit'" in result.stdout
    calls = [c[1] for c in services["ALTracker"].calls]
    assert calls[:4] == [pytest.approx(t, abs=1e-6) for t in _marker_targets(given, layouts)]
    assert calls[4:] == [pytest.approx(t, abs=1e-5) for t in _marker_targets(true, layouts)]
    fitted = parse_board_in_robot(str(out))
    assert [fitted.x_m, fitted.y_m, fitted.z_m, fitted.yaw_deg] == pytest.approx([0.62, -0.105, 0.01, 94.0], abs=1e-5)
    assert services["log"][-1] == ("rest",)
    ended = run_cli("robot", "check-pointing", "--robot", url, "--out", str(tmp_path / "other.json"), input="\n\n")
    assert ended.returncode != 0 and "the input ended before every marker was confirmed; nothing written" in ended.stderr
    assert not (tmp_path / "other.json").exists() and services["log"][-1] == ("rest",)


def test_the_board_in_robot_fit_is_exact_on_a_moved_copy_and_the_file_round_trips(tmp_path):
    board = [(0, 0), (230, 0), (230, 140), (0, 140)]
    for true in [BoardInRobot(0.62, -0.115, 0.0, 90.0), BoardInRobot(0.3, 0.2, -0.04, -135.5), BoardInRobot(0.5, 0, 0.02, 179.0)]:
        fitted = fit_board_in_robot(board, [true.to_robot(x, y, 0) for x, y in board])
        assert [fitted.x_m, fitted.y_m, fitted.z_m, fitted.yaw_deg] == pytest.approx([true.x_m, true.y_m, true.z_m, true.yaw_deg])
        assert parse_board_in_robot(str(fitted.save(tmp_path / "b.json"))) == fitted
    # a marker measured 1 cm off: least squares spreads it (a quarter of it moves the centre)
    points = [BoardInRobot(0.62, -0.115, 0.0, 90.0).to_robot(x, y, 0) for x, y in board]
    points[0] = [points[0][0] + 0.01, points[0][1], 0.0]
    fitted = fit_board_in_robot(board, points)
    centre = fitted.to_robot(115, 70, 0)
    assert centre[0] == pytest.approx(0.62 - 0.07 + 0.0025, abs=1e-9) and centre[1] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(NaoError, match="2 or more points on each side, got 1 and 1"):
        fit_board_in_robot(board[:1], points[:1])
    (tmp_path / "bad.json").write_text('{"x_m": 0.6, "y_m": 0, "z_m": 0}')
    with pytest.raises(NaoError, match="must hold the numbers x_m, y_m, z_m, yaw_deg and nothing else"):
        parse_board_in_robot(str(tmp_path / "bad.json"))
    with pytest.raises(NaoError, match="cannot read board-in-robot file"):
        parse_board_in_robot(str(tmp_path / "missing.json"))

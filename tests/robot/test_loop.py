"""The robot's turn of Fig. S1 over rendered images, recorded in the study database: Table 3's
session b, g, g of puzzle two takes 140 s under C2 and 160 s under C1; an illegal move, an
unclear image and an instruction not carried out are handled without recording anything false."""

from __future__ import annotations

import io

import numpy as np
import pytest

from hrcopt.robot.synthetic import Noise
from hrcopt.robot.loop import ConsoleRobot, RobotLoop, RobotLoopError, run_session, scripted_move, scripted_session
from hrcopt.robot.perception import Perceiver, PuzzleState
from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore
from hrcopt.study.analysis import compare_session

from .conftest import PUZZLES


class FrameList:
    """A camera that gives the rendered images of a list of boards, one per capture."""

    def __init__(self, camera, boards, seed=0, noise=True):
        rng = np.random.default_rng(seed)
        self.images = []
        for board in boards:
            if isinstance(board, np.ndarray):
                self.images.append(board)
                continue
            placements = camera.placements_for(board, rng)
            image, _ = camera.render(placements, camera.random_pose(rng, placements), Noise.realistic(rng) if noise else Noise(), rng,
                                     PuzzleState.of_board(board))
            self.images.append(image)
        self.used = 0

    def capture(self):
        if self.used >= len(self.images):
            raise RobotLoopError("no image left")
        self.used += 1
        return self.images[self.used - 1]

    def close(self):
        pass


def _session(case="C2", puzzle="puzzle-2"):
    study = Study(StudyStore(":memory:"), PUZZLES)
    sid = study.create_participant(StudySettings(RobotSetting.build(case), robot_delay_s=0.0), [puzzle])["sessions"][0]["id"]
    return study, sid


def _boards(actions, case="C2", puzzle="puzzle-2"):
    study, sid = _session(case, puzzle)
    return scripted_session(study, sid, actions)


def _run(layouts, camera, case="C2", puzzle="puzzle-2"):
    study, sid = _session(case, puzzle)
    out = io.StringIO()
    loop = RobotLoop(study, sid, Perceiver(layouts[puzzle]), ConsoleRobot(out))
    decisions = run_session(loop, camera, lambda limit: True, turn_limit_s=20, pause=lambda s: None)
    return study, sid, decisions, out.getvalue()


def test_table_3_session_b_g_g_of_puzzle_two_takes_140_s_under_c2_and_160_s_under_c1(layouts, cameras):
    boards = _boards("bgg")
    assert [b.by_slot for b in boards] == [{}, {"B": "orange"}, {}, {"A": "orange"}, {"A": "orange", "B": "blue"}]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards))
    assert [(d.human_action, d.robot_action, d.robot_cube, d.robot_slot) for d in decisions] == [
        ("b", "c", "orange", "B"), ("g", "w", None, None), ("g", None, None, None)]
    assert [d.iteration_time_s for d in decisions] == [80, 40, 20]
    assert study.state(sid)["task_time_s"] == 140 and study.state(sid)["status"] == "finished"
    assert "robot says: Take the orange cube off slot B." in said and "robot says: I pass my turn." in said
    comparison = compare_session(study.store.session(sid), study.store.turns(sid))
    assert (comparison.measured.total_time_s, comparison.deduced.case, comparison.deduced.total_time_s) == (140, "C1", 160)
    # C1 over the same images: the robot places the second cube (Table 3's first row)
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards), case="C1")
    assert [(d.human_action, d.robot_action) for d in decisions] == [("b", "c"), ("g", "g")]
    assert study.state(sid)["task_time_s"] == 160
    assert "robot points at cube blue" in said and "robot points at slot B (145, 70, 0) mm" in said


def test_a_whole_puzzle_with_errors_the_robot_corrects(layouts, cameras):
    """Puzzle one under C2: the robot corrects each error (c), lets the well-doing human go on
    (w), and places a cube after a pass (g): 80 + 40 + 80 + 60 + 20 s."""
    boards = _boards("bgbwg", case="C2", puzzle="puzzle-1")
    study, sid, decisions, _ = _run(layouts, FrameList(cameras["puzzle-1"], boards, seed=4), case="C2", puzzle="puzzle-1")
    assert [(d.human_action, d.robot_action) for d in decisions] == [("b", "c"), ("g", "w"), ("b", "c"), ("w", "g"), ("g", None)]
    assert [t["human_action"] for t in study.store.turns(sid)] == list("bgbwg")
    assert study.state(sid)["task_time_s"] == 280 and study.state(sid)["status"] == "finished"


def test_an_illegal_move_is_said_and_not_recorded_and_the_session_goes_on(layouts, cameras):
    puzzle = PUZZLES["puzzle-2"]
    empty, orange_a = puzzle.empty_board(), puzzle.empty_board().place("orange", "A")
    two = orange_a.place("blue", "B")
    boards = [empty, orange_a, orange_a.remove("A").place("orange", "B"), orange_a, two]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))
    assert "That is not a legal move: cube orange was moved from slot A to slot B" in said
    assert [t["human_action"] for t in study.store.turns(sid)] == ["g", "g"]
    assert study.state(sid)["task_time_s"] == 20 + 20 + 20


def test_an_unclear_image_is_taken_again_and_an_instruction_not_carried_out_is_repeated(layouts, cameras):
    puzzle = PUZZLES["puzzle-2"]
    blank = np.full((480, 640, 3), 90, np.uint8)  # the camera saw nothing: the robot looks again
    orange_b = puzzle.empty_board().place("orange", "B")
    boards = [puzzle.empty_board(), blank, orange_b, orange_b, puzzle.empty_board(), puzzle.empty_board().place("orange", "A"),
              puzzle.empty_board().place("orange", "A").place("blue", "B")]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))
    assert said.count("Take the orange cube off slot B.") == 2  # said, then said again once
    assert study.state(sid)["task_time_s"] == 140


def test_a_board_that_never_shows_the_instruction_stops_the_loop_and_the_session_stays_open(layouts, cameras):
    puzzle = PUZZLES["puzzle-2"]
    orange_b = puzzle.empty_board().place("orange", "B")
    boards = [puzzle.empty_board(), orange_b] + [orange_b] * 4
    with pytest.raises(RobotLoopError, match="expected no cube on the board; the session stays open"):
        _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))


def test_the_scripted_human_refuses_a_move_the_board_does_not_allow():
    board = PUZZLES["puzzle-2"].empty_board().place("orange", "A")
    assert scripted_move(board, "g") == ("blue", "B")
    with pytest.raises(RobotLoopError, match="no bad move is possible"):
        scripted_move(board, "b")
    with pytest.raises(RobotLoopError, match="must be one of g, w, b, got 'x'"):
        _boards("gx")


def test_the_loop_refuses_a_perceiver_of_another_board(layouts):
    study, sid = _session()
    with pytest.raises(RobotLoopError, match="the perceiver's board is 'puzzle-1'"):
        RobotLoop(study, sid, Perceiver(layouts["puzzle-1"]), ConsoleRobot(io.StringIO()))


def test_the_human_clock_starts_when_the_robots_turn_is_over():
    """Study.begin_turn: the human's 20 s count from the end of the robot's turn (speaking,
    pointing, waiting for its instruction), not from when the decision was recorded."""
    from hrcopt.study.session import SessionStateError

    clock = [1000.0]
    study = Study(StudyStore(":memory:"), PUZZLES, clock=lambda: clock[0])
    sid = study.create_participant(StudySettings(RobotSetting.build("C2"), robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    with pytest.raises(SessionStateError, match="is not active"):
        study.begin_turn(sid)
    study.start(sid)
    study.play_turn(sid, "orange", "B")  # robot c at t = 1000
    clock[0] = 1060.0                      # the robot spoke, pointed, saw the cube taken off
    study.begin_turn(sid)
    clock[0] = 1070.0                      # the human moves 10 s later: within the 20 s
    turn = study.play_turn(sid, "orange", "A").turn
    assert not turn["timed_out"] and turn["human_duration_s"] == 10.0

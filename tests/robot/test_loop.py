"""The robot's turn of Fig. S1, recorded in the study database. Over rendered images of the
puzzle: Table 3's session b, g, g of puzzle two takes 140 s under C2 and 160 s under C1; an
illegal move, an unclear image and an instruction not carried out are handled without recording
anything false, and never stop the session. From JSON lines: the shipped handover task played to its end, each of the
cobot's answers the framework's robot's (d_{M,S}, Eq. 6) in the state it was in."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from hrcopt.robot.synthetic import Noise
from hrcopt.robot.loop import ConsoleRobot, RobotLoop, RobotLoopError, scripted_move, scripted_session
from hrcopt.robot.perception import MIN_FRAMES, Perceiver, PuzzleState
from hrcopt.core.task import Turn
from hrcopt.robot.sources import MAX_RETAKES, BoardCamera, JsonSource
from hrcopt.study.simulate import SimulatedClock
from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore
from hrcopt.study.analysis import compare_session

from .conftest import PUZZLES


class FrameList:
    """A camera that gives the rendered frames of a list of moments, one frame per capture: each
    moment a board (MIN_FRAMES frames of it still, from one pose), an image (MIN_FRAMES times),
    or (either, n): n frames of it."""

    def __init__(self, camera, moments, seed=0, noise=True):
        rng = np.random.default_rng(seed)
        self.images = []
        for moment in moments:
            board, frames = moment if isinstance(moment, tuple) else (moment, MIN_FRAMES)
            if isinstance(board, np.ndarray):
                self.images += [board] * frames
                continue
            placements = camera.placements_for(board, rng)
            images, _ = camera.still_frames(placements, camera.random_pose(rng, placements), Noise.realistic(rng) if noise else Noise(),
                                            rng, frames, PuzzleState.of_board(board))
            self.images += images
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
    clock = SimulatedClock()
    loop = RobotLoop(study, sid, BoardCamera(camera, Perceiver(layouts[puzzle]), lambda limit: True, pause=clock.advance, clock=clock),
                     ConsoleRobot(out))
    decisions = loop.run()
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


def test_an_instruction_never_carried_out_is_said_four_times_and_the_next_turn_sees_the_board_as_it_is(layouts, cameras):
    """Patient, never stuck: the robot says its instruction, then again three times; then the
    human's turn starts, and the board still shows the bad placement: the human's b again (the
    board as the camera sees it), corrected again (Eq. 11 under C2)."""
    puzzle = PUZZLES["puzzle-2"]
    empty, orange_a, orange_b = puzzle.empty_board(), puzzle.empty_board().place("orange", "A"), puzzle.empty_board().place("orange", "B")
    boards = [empty, orange_b] + [orange_b] * 4 + [orange_b, empty, orange_a, orange_a.place("blue", "B")]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))
    assert [(t["human_action"], t["robot_action"]) for t in study.store.turns(sid)] == [("b", "c"), ("b", "c"), ("g", "w"), ("g", None)]
    assert said.count("Take the orange cube off slot B.") == 4 + 1
    assert study.state(sid)["status"] == "finished" and study.state(sid)["task_time_s"] == 80 + 80 + 40 + 20


def test_a_board_still_unclear_after_asking_for_a_clear_view_is_the_humans_pass(layouts, cameras):
    """A look of unclear frames (the three a settled board needs, 1 s at 0.5 s apart, and
    MAX_RETAKES - 1 more), the robot asks for a clear view, a look as long again: the turn is
    recorded as a pass (w), the robot answers it (C2 places the orange cube: 0 + 60 s), and the
    session goes on."""
    puzzle = PUZZLES["puzzle-2"]
    blank = np.full((480, 640, 3), 90, np.uint8)
    orange_a = puzzle.empty_board().place("orange", "A")
    look = MIN_FRAMES + MAX_RETAKES - 1
    boards = [puzzle.empty_board(), (blank, 2 * look), orange_a, orange_a.place("blue", "B")]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))
    assert said.count("I cannot see the board well.") == 1 and said.count("I still cannot see the board: I count this turn as a pass.") == 1
    assert [(t["human_action"], t["timed_out"], t["robot_action"]) for t in study.store.turns(sid)] == [("w", False, "g"), ("g", False, None)]
    assert study.state(sid)["task_time_s"] == 60 + 20


def test_a_board_not_put_back_after_an_illegal_move_is_the_humans_pass(layouts, cameras):
    puzzle = PUZZLES["puzzle-2"]
    orange_a, orange_b = puzzle.empty_board().place("orange", "A"), puzzle.empty_board().place("orange", "B")
    boards = [puzzle.empty_board(), orange_a] + [orange_b] * 5 + [orange_a.place("blue", "B")]
    study, sid, decisions, said = _run(layouts, FrameList(cameras["puzzle-2"], boards, noise=False))
    assert said.count("Please put the board back as it was: orange in A.") == 1 + 3
    assert "The board is not as it was: I count this turn as a pass." in said
    assert [(t["human_action"], t["robot_action"]) for t in study.store.turns(sid)] == [("g", "w"), ("w", "g")]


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
        RobotLoop(study, sid, BoardCamera(FrameList(None, []), Perceiver(layouts["puzzle-1"]), lambda limit: True),
                  ConsoleRobot(io.StringIO()))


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


# -- a task without a camera: the shipped handover line, from JSON lines -----------------------------
HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"
#: the worker fastens, drops a part, fastens (given as the state seen after it), lets the turn
#: run out, and the cobot's help completes the line
WORKER = ['{"action": "fasten"}', '{"action": "drop"}', '{"state": {"done": 2, "tool_ready": false, "misaligned": false}}',
          '{"timed_out": true}']


def _task_session(metrics="fast"):
    from hrcopt.scenario import load_scenario
    from hrcopt.study.plays import TaskSetting

    scenario = load_scenario(HANDOVER)
    study = Study(StudyStore(":memory:"), PUZZLES)
    setting = TaskSetting(scenario.name, metrics)
    sid = study.create_participant(StudySettings(setting, robot_delay_s=0.0), sessions=1)["sessions"][0]["id"]
    return scenario, study, sid


def _play_lines(lines, metrics="fast"):
    scenario, study, sid = _task_session(metrics)
    out = io.StringIO()
    decisions = RobotLoop(study, sid, JsonSource(io.StringIO("\n".join(lines) + "\n"), "worker.jsonl"), ConsoleRobot(out)).run()
    return scenario, study, sid, decisions, out.getvalue()


@pytest.mark.parametrize("metrics", ["fast", "shared", "plain"])
def test_the_handover_task_is_played_from_json_lines_and_the_cobot_decides_as_the_framework_robot(metrics):
    """Every recorded answer is d_{M,S} (Eq. 6) of the scenario's robot under the metric set in
    the state the turn started from; the accounted time of a turn is the two actions' durations."""
    worker = ["fasten", "drop", "fasten", None, "fasten", "fasten", "fasten"]  # None: the turn ran out
    lines = [json.dumps({"action": a} if a else {"timed_out": True}) for a in worker]
    scenario, study, sid, decisions, said = _play_lines(lines, metrics)
    task, robot = scenario.task, scenario.robot(metrics)
    durations = {(a.name, x.name): x.duration for a in scenario.agents for x in a.actions}
    state = task.initial_state()
    turns = study.store.turns(sid)
    assert [t["human_action"] for t in turns] == [a or "wait" for a in worker[:len(turns)]]
    assert [bool(t["timed_out"]) for t in turns] == [a is None for a in worker[:len(turns)]]
    for decision, turn in zip(decisions, turns, strict=True):
        played = Turn.begin(state).play(decision.human_action)
        assert decision.robot_action == (None if played.over else robot.action(played))
        if decision.robot_action is not None:
            assert decision.iteration_time_s == durations["worker", decision.human_action] + durations["cobot", decision.robot_action]
            played = played.play(decision.robot_action)
        else:
            assert decision.iteration_time_s == durations["worker", decision.human_action]
        state = played.state
        assert decision.state == task.state_document(state) == json.loads(turn["state_after"])
    assert state.complete and decisions[-1].complete and study.state(sid)["status"] == "finished"
    assert study.state(sid)["task_time_s"] == sum(d.iteration_time_s for d in decisions)
    assert said.splitlines()[-1] == "robot says: The task is complete."


def test_under_fast_the_slower_cobot_yields_fixes_a_drop_and_helps_after_a_wait():
    """Eq. 13 (faster-agent-yields): the cobot (25 s) yields to the faster worker (10 s), may
    only fix a dropped part (15 s), and fastens when the worker waits: 10 + 25 + 10 + 25 s."""
    _, study, sid, decisions, said = _play_lines(WORKER)
    assert [d.robot_action for d in decisions] == ["wait", "fix", "wait", "help"]
    assert [d.iteration_time_s for d in decisions] == [10, 25, 10, 25] and study.state(sid)["task_time_s"] == 70
    assert "robot says: I realign the dropped part." in said and "robot says: I fasten the next part." in said


def test_a_line_the_task_cannot_use_is_said_not_recorded_and_the_loop_reads_on():
    lines = ['{"action": "fix"}', '{"state": {"done": 3}}', *WORKER]
    _, study, sid, decisions, said = _play_lines(lines)
    assert "robot says: That is not a legal move now: 'fix'; possible: fasten, wait, drop." in said
    assert ('robot says: That state is not what any of your actions gives now (fasten gives {"done": 1, "tool_ready": false, '
            '"misaligned": false}; wait gives {"done": 0, ') in said
    assert [t["human_action"] for t in study.store.turns(sid)] == ["fasten", "drop", "fasten", "wait"]


def test_lines_that_run_out_or_are_not_json_objects_stop_the_loop_and_the_session_stays_open():
    with pytest.raises(RobotLoopError, match=r"worker.jsonl ended after line 2; session S-\w+ stays open"):
        _play_lines(WORKER[:2])
    with pytest.raises(RobotLoopError, match=r"worker.jsonl line 2: expected a JSON object, got 'fasten'"):
        _play_lines([WORKER[0], "fasten"])
    with pytest.raises(RobotLoopError, match=r"line 1: unknown key 'cubes'; expected action, state, cube, slot, duration_s, timed_out"):
        _play_lines(['{"cubes": 1}'])
    with pytest.raises(RobotLoopError, match=r"line 1: a turn of task 'handover' gives the human's action or the state after it, "
                                             r"got action, state"):
        _play_lines(['{"action": "wait", "state": {"done": 0}}'])
    with pytest.raises(RobotLoopError, match=r"line 1: unknown key 'parts' in a state of task 'handover'; expected done, "
                                             r"tool_ready, misaligned"):
        _play_lines(['{"state": {"parts": 1}}'])
    with pytest.raises(RobotLoopError, match=r"line 1: tool_ready must be true or false in a state of task 'handover', got 1"):
        _play_lines(['{"state": {"tool_ready": 1}}'])
    scenario, study, sid = _task_session()
    with pytest.raises(RobotLoopError):
        RobotLoop(study, sid, JsonSource(io.StringIO(WORKER[0] + "\n"), "w"), ConsoleRobot(io.StringIO())).run()
    assert study.state(sid)["status"] == "active" and len(study.store.turns(sid)) == 1
    # the session resumes where it stopped, from the next lines
    RobotLoop(study, sid, JsonSource(io.StringIO("\n".join(WORKER[1:])), "w"), ConsoleRobot(io.StringIO())).run()
    assert study.state(sid)["status"] == "finished" and len(study.store.turns(sid)) == 4


def test_json_lines_play_the_puzzle_too_table_3_under_c2():
    """A puzzle session from JSON moves (a cube and a slot): Table 3's b, g, g; a move the board
    does not allow (a taken slot) is said, not recorded."""
    study, sid = _session()
    out = io.StringIO()
    lines = ['{"cube": "orange", "slot": "B"}', '{"cube": "orange", "slot": "A"}', '{"cube": "blue", "slot": "A"}',
             '{"cube": "blue", "slot": "B"}']
    decisions = RobotLoop(study, sid, JsonSource(io.StringIO("\n".join(lines)), "moves"), ConsoleRobot(out)).run()
    assert [(d.human_action, d.robot_action) for d in decisions] == [("b", "c"), ("g", "w"), ("g", None)]
    assert study.state(sid)["task_time_s"] == 140
    assert "robot says: That is not a legal move: slot 'A' is taken; empty slots: B." in out.getvalue()


def test_a_camera_cannot_watch_a_task_without_a_board(layouts):
    _, study, sid = _task_session()
    with pytest.raises(RobotLoopError, match="plays task 'handover', which has no board for a camera to see"):
        RobotLoop(study, sid, BoardCamera(FrameList(None, []), Perceiver(layouts["puzzle-2"]), lambda limit: True),
                  ConsoleRobot(io.StringIO()))


def test_a_decision_is_read_back_from_its_dictionary():
    from hrcopt.robot.loop import Decision, PointTarget

    decision = Decision("s1", 2, "g", False, "g", "Put the blue cube in slot B.", "orange", "A", "blue", "B",
                        (PointTarget("cube blue", 143.0, -58.0, 40.0), PointTarget("slot B", 145.0, 70.0, 0.0)), 80.0, 160.0,
                        True, {"g": 1.0}, None)
    assert Decision.from_dict(json.loads(json.dumps(decision.as_dict()))) == decision

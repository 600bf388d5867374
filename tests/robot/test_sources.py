"""What the human did, from the task's state seen after it: the task's own dynamics say which
action it was; a state two actions give is ambiguous, never guessed; a key or a value the task's
states do not have is refused naming it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hrcopt.robot.loop import RobotLoopError
from hrcopt.robot.perception import PuzzleState
from hrcopt.robot.sources import JsonSource, actions_giving
from hrcopt.scenario import load_scenario, parse_scenario

HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


def test_the_action_is_the_one_whose_effect_is_the_state_seen():
    task = load_scenario(HANDOVER).task
    start = task.state(1, ["tool_ready"])
    found, gives = actions_giving(task, start, 0, {"done": 3, "tool_ready": True, "misaligned": False})
    assert found == ("fasten",)  # with the tool in hand, the worker fastens two parts at a time
    assert gives["drop"] == {"done": 1, "tool_ready": True, "misaligned": True}
    assert gives["wait"] == task.state_document(start)
    # a key left out has its value in the first state: here, no tool in hand, which no action gives
    assert actions_giving(task, start, 0, {"done": 3})[0] == ()


def test_a_state_two_actions_give_is_ambiguous_and_the_source_asks_which():
    import tomllib

    document = tomllib.loads(HANDOVER.read_text())
    worker = document["agents"][0]
    worker["actions"].append({"name": "look", "duration": 2, "progress": 0})  # no effect on the state, as wait
    document["behaviour"]["worker"] = {"fasten": 0.6, "wait": 0.15, "look": 0.1, "drop": 0.15}
    task = parse_scenario(document, "look.toml").task
    found, _ = actions_giving(task, task.initial_state(), 0, {"done": 0})
    assert found == ("wait", "look")


@pytest.mark.parametrize("seen, message", [
    ({"parts": 1}, "unknown key 'parts' in a state of task 'handover'; expected done, tool_ready, misaligned"),
    ({"tool_ready": 1}, "tool_ready must be true or false in a state of task 'handover', got 1"),
    ({"done": True}, "done must be a number in a state of task 'handover', got true"),
])
def test_a_state_the_task_does_not_have_is_refused_naming_the_key(seen, message):
    task = load_scenario(HANDOVER).task
    with pytest.raises(RobotLoopError, match=message):
        actions_giving(task, task.initial_state(), 0, seen)


def test_a_file_that_cannot_be_read_is_one_error(tmp_path):
    with pytest.raises(RobotLoopError, match="cannot read the JSON lines .*missing.jsonl"):
        JsonSource.open(str(tmp_path / "missing.jsonl"))
    (tmp_path / "w.jsonl").write_text('{"action": "fasten"}\n')
    source = JsonSource.open(str(tmp_path / "w.jsonl"))
    assert source.name == str(tmp_path / "w.jsonl")
    source.close()
    assert source.lines.closed


# -- JSON lines and typed lines over a study session of the handover line -------------------------------
def _session(turn_limit_s=20.0):
    from hrcopt.study import Study, StudySettings, StudyStore
    from hrcopt.study.plays import TaskSetting

    from .conftest import PUZZLES

    study = Study(StudyStore(":memory:"), PUZZLES)
    setting = TaskSetting(load_scenario(HANDOVER).name, "fast")
    return study, study.create_participant(StudySettings(setting, turn_limit_s, 0.0), sessions=1)["sessions"][0]["id"]


def _run(study, sid, source):
    import io

    from hrcopt.robot.loop import ConsoleRobot, RobotLoop

    said = io.StringIO()
    return RobotLoop(study, sid, source, ConsoleRobot(said)).run(), said.getvalue()


def test_every_kind_of_line_gives_its_move_and_the_durations_given_are_recorded():
    """An action by name, the state after it, a turn left to the clock: each one turn. A line's
    duration_s is the human's recorded duration; over the 20 s turn limit it is a turn left to
    the clock (the task's timeout action, wait, lasting the limit); without it the study's clock
    measures the turn (reading a line takes well under a second)."""
    import io

    study, sid = _session()
    lines = ['{"action": "drop", "duration_s": 25}', "", '{"action": "drop"}',
             '{"state": {"done": 2, "tool_ready": false, "misaligned": false}, "duration_s": 8.5}', '{"timed_out": true}']
    decisions, _ = _run(study, sid, JsonSource(io.StringIO("\n".join(lines)), "worker.jsonl"))
    turns = study.store.turns(sid)
    assert [(t["human_action"], bool(t["timed_out"])) for t in turns] == [("wait", True), ("drop", False), ("fasten", False),
                                                                          ("wait", True)]
    assert [t["human_duration_s"] for t in (turns[0], turns[2], turns[3])] == [20.0, 8.5, 20.0]
    assert turns[1]["human_duration_s"] < 1
    # Eq. 13: the cobot (25 s) fastens when the worker waits, fixes a drop, yields to a fastening worker (10 s)
    assert [d.robot_action for d in decisions] == ["help", "fix", "wait", "help"]
    assert study.state(sid)["status"] == "finished"


@pytest.mark.parametrize("line, message", [
    ("fasten", r"worker.jsonl line 3: expected a JSON object, got 'fasten' \(Expecting value\)"),
    ('["fasten"]', "worker.jsonl line 3: expected a JSON object, got list"),
    ('{"action": "fasten", "duration_s": -1}', r"worker.jsonl line 3: duration_s must be in \[0, 3600\] s, got -1"),
    ('{"action": "fasten", "duration_s": "8"}', 'worker.jsonl line 3: duration_s must be a number of seconds, got "8"'),
    ('{"action": "fasten", "duration_s": true}', "worker.jsonl line 3: duration_s must be a number of seconds, got true"),
    ('{"timed_out": true, "duration_s": 3}', "worker.jsonl line 3: a turn left to the clock gives nothing else, got duration_s"),
    ('{"timed_out": "yes"}', 'worker.jsonl line 3: timed_out must be true or false, got "yes"'),
    ('{"cube": "red", "slot": "A"}', "worker.jsonl line 3: a turn of task 'handover' gives the human's action or the state"),
])
def test_a_malformed_line_stops_the_loop_naming_it_and_nothing_recorded_is_lost(line, message):
    """The two turns before the bad line stay recorded, the session stays open, and the lines
    after it resume it to the same end as lines without the bad one."""
    import io

    from hrcopt.robot.loop import RobotLoopError

    good = ['{"action": "fasten"}', '{"action": "drop"}', '{"action": "fasten"}', '{"timed_out": true}']
    study, sid = _session()
    with pytest.raises(RobotLoopError, match=message):
        _run(study, sid, JsonSource(io.StringIO("\n".join(good[:2] + [line] + good[2:])), "worker.jsonl"))
    assert study.state(sid)["status"] == "active"
    assert [t["human_action"] for t in study.store.turns(sid)] == ["fasten", "drop"]
    _run(study, sid, JsonSource(io.StringIO("\n".join(good[2:])), "worker.jsonl"))
    straight, straight_sid = _session()
    _run(straight, straight_sid, JsonSource(io.StringIO("\n".join(good)), "worker.jsonl"))
    columns = ("human_action", "robot_action", "iteration_time_s", "state_after")
    assert [tuple(t[c] for c in columns) for t in study.store.turns(sid)] == \
           [tuple(t[c] for c in columns) for t in straight.store.turns(straight_sid)]
    assert study.state(sid)["status"] == "finished" and study.state(sid)["task_time_s"] == 70


def test_a_live_source_says_a_bad_line_and_reads_the_next():
    import io

    refused = []
    study, sid = _session()
    lines = ['{"action": "fasten"}', "{fasten", '{"action": "drop"}', '{"action": "fasten"}', '{"timed_out": true}']
    _run(study, sid, JsonSource(io.StringIO("\n".join(lines)), "/hrcopt/human", refused=refused.append))
    assert refused == ["/hrcopt/human line 2: expected a JSON object, got '{fasten' (Expecting property name enclosed in double "
                       "quotes); not recorded"]
    assert len(study.store.turns(sid)) == 4 and study.state(sid)["status"] == "finished"


def test_the_left_over_lines_of_a_finished_session_are_counted():
    import io

    study, sid = _session()
    source = JsonSource(io.StringIO('{"action": "wait"}\n{"action": "fasten"}\n{"action": "fasten"}\n\n{"action": "drop"}\n'
                                    '{"action": "fasten"}\n'), "worker.jsonl")
    decisions, _ = _run(study, sid, source)
    assert [d.robot_action for d in decisions] == ["help", "wait", None]  # 1 + 1 + 1 parts: done after line 3
    assert source.unread() == 2


def test_the_experimenter_types_each_turn_asked_with_the_possible_actions():
    """Typed words: an action's name, ``timeout``; a line it cannot use is said on the prompt and
    asked again, nothing recorded for it."""
    import io

    from hrcopt.robot.sources import TypedSource

    prompt = io.StringIO()
    study, sid = _session()
    typed = io.StringIO("fasten\n\nfasten twice over\ndrop\nfix\nfasten\ntimeout\n")
    decisions, said = _run(study, sid, TypedSource(typed, prompt))
    assert [(t["human_action"], bool(t["timed_out"])) for t in study.store.turns(sid)] == [
        ("fasten", False), ("drop", False), ("fasten", False), ("wait", True)]
    assert [d.robot_action for d in decisions] == ["wait", "fix", "wait", "help"]
    asked = prompt.getvalue().splitlines()
    assert asked[0] == "turn 1, worker's action (fasten, wait, drop or timeout) within 20 s:"
    assert asked[3] == "typed line 3: expected one of worker's actions (fasten, wait, drop) or timeout, got 'fasten twice over'; " \
                       "not recorded"
    assert "robot says: That is not a legal move now: 'fix'; possible: fasten, wait, drop." in said


def test_typed_moves_on_the_puzzle_give_table_3_under_c2():
    import io

    from hrcopt.robot.loop import ConsoleRobot, RobotLoop
    from hrcopt.robot.sources import TypedSource
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore

    from .conftest import PUZZLES

    study = Study(StudyStore(":memory:"), PUZZLES)
    sid = study.create_participant(StudySettings(RobotSetting.build("C2"), robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    prompt = io.StringIO()
    decisions = RobotLoop(study, sid, TypedSource(io.StringIO("orange B\norange\norange A\nblue B\n"), prompt),
                          ConsoleRobot(io.StringIO())).run()
    assert [(d.human_action, d.robot_action) for d in decisions] == [("b", "c"), ("g", "w"), ("g", None)]
    assert study.state(sid)["task_time_s"] == 140
    asked = prompt.getvalue().splitlines()
    assert asked[0] == "turn 1, the human's move (CUBE SLOT, pass or timeout) within 20 s:"
    assert asked[2] == "typed line 2: expected a cube and a slot (blue A), pass or timeout, got 'orange'; not recorded"


# -- the camera: decisions on a settled board only ------------------------------------------------------
def _camera_session(layouts, frames, **settle):
    """A camera source over ``frames`` (a test_loop.FrameList) in a new session of puzzle two under
    C2, on simulated time (frames as far apart as the pauses between captures)."""
    import io

    from hrcopt.robot.loop import ConsoleRobot, RobotLoop
    from hrcopt.robot.perception import Perceiver
    from hrcopt.robot.sources import BoardCamera
    from hrcopt.study.simulate import SimulatedClock
    from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore

    from .conftest import PUZZLES

    study = Study(StudyStore(":memory:"), PUZZLES)
    sid = study.create_participant(StudySettings(RobotSetting.build("C2"), robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    clock = SimulatedClock()
    source = BoardCamera(frames, Perceiver(layouts["puzzle-2"]), lambda limit: True, pause=clock.advance, clock=clock, **settle)
    loop = RobotLoop(study, sid, source, ConsoleRobot(io.StringIO()))
    loop.start()
    return loop, source


def test_a_cube_carried_low_across_the_board_is_decided_on_only_where_it_is_set_down(layouts, cameras):
    """A hand carries the orange cube 3 mm above the sheet (below what its marker's size can tell
    from a placed cube's) over slot A, pausing there 0.4 s, to slot B, sets it down and leaves.
    A frame alone reads the cube in slot A; the loop decides on the settled board only: orange in
    B, the human's b (Eq. 10: A is the orange cube's slot), never A."""
    import numpy as np

    from hrcopt.robot.perception import Perceiver
    from hrcopt.robot.synthetic import HandMove, Noise, moving_hand_frames

    from .conftest import PUZZLES
    from .test_loop import FrameList

    puzzle, camera = PUZZLES["puzzle-2"], cameras["puzzle-2"]
    rng = np.random.default_rng(3)
    placements = camera.placements_for(puzzle.empty_board(), rng)
    pose = camera.random_pose(rng, placements)
    (ax, ay), (bx, by) = camera.layout.slots["A"], camera.layout.slots["B"]
    start = placements["orange"]
    move = HandMove(((start.x_mm, start.y_mm, 3.0), (ax, ay, 3.0), (bx, by, 3.0), (bx, by + 150.0, 60.0)), 150.0,
                    (0.0, 0.4, 0.3, 0.0), release=2)
    images, truths = moving_hand_frames(camera, placements, pose, Noise(), rng, move, carried="orange", frame_s=0.5)
    perceiver = Perceiver(camera.layout)
    alone = [perceiver.perceive(image) for image in images]
    assert any(s.exact and s.by_slot == {"A": "orange"} for s in alone)  # what deciding on one frame would take
    assert truths[-1].state.by_slot == {"B": "orange"}
    first, _ = camera.still_frames(placements, pose, Noise(), rng, 3, PuzzleState.of_board(puzzle.empty_board()))
    frames = FrameList(None, [(image, 1) for image in first + images])
    loop, source = _camera_session(layouts, frames)
    source.begin(loop)
    move_seen = source.next_move(loop)
    assert (move_seen.cube, move_seen.slot) == ("orange", "B")
    decided_on = truths[frames.used - len(first) - 1].state  # the truth of the frame it decided on: the cube let go
    assert decided_on.exact and decided_on.by_slot == {"B": "orange"}


def test_a_board_seen_in_fewer_frames_than_the_settle_rule_asks_is_not_decided_on(layouts, cameras):
    """Orange in A in two frames (0.5 s), then in B: the loop decides on B, seen in three
    frames over 1 s; with settle 2 s, the same three frames are not enough: it takes five."""
    from .conftest import PUZZLES
    from .test_loop import FrameList

    empty = PUZZLES["puzzle-2"].empty_board()
    moments = [(empty, 5), (empty.place("orange", "A"), 2), (empty.place("orange", "B"), 5)]
    frames = FrameList(cameras["puzzle-2"], moments, noise=False)
    loop, source = _camera_session(layouts, frames)
    source.begin(loop)
    assert (source.next_move(loop).slot, frames.used) == ("B", 5 + 2 + 3)
    frames = FrameList(cameras["puzzle-2"], moments, noise=False)
    loop, source = _camera_session(layouts, frames, settle_s=2.0)
    source.begin(loop)
    assert (source.next_move(loop).slot, frames.used) == ("B", 5 + 2 + 5)


@pytest.mark.parametrize(("settle", "message"), [
    ({"settle_s": -1.0}, "settle must be a number of seconds in [0, 60], got -1.0"),
    ({"settle_s": "1"}, "settle must be a number of seconds in [0, 60], got '1'"),
    ({"min_frames": 0}, "min_frames must be a whole number of frames in [1, 100], got 0"),
    ({"min_frames": 2.5}, "min_frames must be a whole number of frames in [1, 100], got 2.5"),
    ({"recapture_s": 0.0}, "recapture must be more than 0 s, got 0.0"),
])
def test_a_bad_settle_rule_is_refused_naming_the_parameter(layouts, settle, message):
    from hrcopt.errors import HrcoptError
    from hrcopt.robot.perception import Perceiver
    from hrcopt.robot.sources import BoardCamera

    with pytest.raises(HrcoptError, match=re.escape(message)):
        BoardCamera(None, Perceiver(layouts["puzzle-2"]), lambda limit: True, **settle)

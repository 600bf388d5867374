"""A study session (Sec. 5.3.1): the protocol (two training puzzles, then three of the five), the
turns recorded with their durations, utilities and timestamps, Table 3's session, a turn not
played in time, resuming after a restart, concurrent requests for one turn, the recorded
iterations against the assembly task's replay; and the session code's own helpers: a session's
puzzle read once per definition (and the same as reading it afresh), and the participant's
view, which drops the condition at any depth."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import HrcoptError
from hrcopt.study import (
    InvalidMoveError,
    RobotSetting,
    SessionNotFoundError,
    SessionStateError,
    Study,
    StudySettings,
    StudyStore,
    load_puzzles,
)
from hrcopt.study.analysis import compare_session
from hrcopt.study.puzzles import Puzzle
from hrcopt.study.session import EXPERIMENTER_ONLY, participant_view
from hrcopt.tasks.assembly import Durations, replay, robot
from tests.study.helpers import PUZZLES, TABLE3_MOVES, Clock, one_session


def test_a_sessions_puzzle_is_read_once_per_definition_and_equals_a_fresh_read():
    puzzle = load_puzzles()["puzzle-3"]
    text = json.dumps(puzzle.as_dict())
    first = Study.puzzle_of({"id": "S-1", "puzzle": text})
    assert first == Puzzle.from_dict(json.loads(text)) == puzzle
    assert Study.puzzle_of({"id": "S-2", "puzzle": text}) is first  # the same definition: not read again
    other = dict(puzzle.as_dict(), name="Another name")
    assert Study.puzzle_of({"id": "S-3", "puzzle": json.dumps(other)}).name == "Another name"


def test_the_participants_view_drops_the_condition_at_any_depth_and_keeps_everything_else():
    doc = {"case": "C3", "i1": 0.6, "turns": [{"k": 1, "utilities": {"g": 1.0}, "t_C1": 3.0, "says": None, "ok": True}],
           "nested": {"i2": 0.2, "deeper": [[{"t_C2": 1.0, "kept": 2}]]}, "n": 1.5}
    view = participant_view(doc)
    assert view == {"turns": [{"k": 1, "says": None, "ok": True}], "nested": {"deeper": [[{"kept": 2}]]}, "n": 1.5}
    assert not EXPERIMENTER_ONLY & set(json.dumps(view).replace('"', " ").split())


def test_table3_scenario_is_140_s_measured_under_c2_and_160_s_deduced_under_c1(study, clock):
    _, sid = one_session(study)
    for cube, slot in TABLE3_MOVES:
        clock.t += 5
        result = study.play_turn(sid, cube, slot)
    assert result.state["status"] == "finished"
    turns = study.store.turns(sid)
    assert [(t["human_action"], t["robot_action"], t["iteration_time_s"]) for t in turns] == [
        ("b", "c", 80.0), ("g", "w", 40.0), ("g", None, 20.0)]
    assert [t["robot_says"] for t in turns] == ["Take the blue cube off slot A.", "I pass my turn.", None]
    c = compare_session(study.store.session(sid), turns)
    assert (c.measured.case, c.measured.total_time_s, len(c.measured.iterations)) == ("C2", 140.0, 3)
    assert (c.deduced.case, c.deduced.total_time_s, len(c.deduced.iterations)) == ("C1", 160.0, 2)
    assert [(i.human, i.robot) for i in c.deduced.iterations] == [("b", "c"), ("g", "g")]
    assert c.replay_agrees and c.deduced.assumed_actions == 0
    # the same as the assembly task's replay (Table 3)
    assert sum(i.time for i in replay(robot("C1", Durations((20, 0, 20), (60, 20, 60))), "bgg", cubes=2)) == 160


def test_each_turn_records_measured_duration_utilities_and_timestamps(study, clock):
    _, sid = one_session(study)
    clock.t += 7.5
    study.play_turn(sid, "blue", "A", client_duration_s=7.4)
    t = study.store.turns(sid)[0]
    assert t["human_duration_s"] == pytest.approx(7.5) and t["client_duration_s"] == pytest.approx(7.4)
    assert json.loads(t["utilities"]) == pytest.approx({"g": -4 / 3, "w": 0.0, "c": 4 / 3})
    assert t["turn_started_at"] < t["acted_at"] <= t["committed_at"]
    # the next human turn's clock starts when the answer is shown (robot delay 1 s)
    assert study.store.session(sid)["human_turn_started_at"] == pytest.approx(t["committed_at"] + 1.0)


def test_a_turn_not_played_within_20_s_is_recorded_as_a_pass(study, clock):
    _, sid = one_session(study)
    clock.t += 20  # the page says time is up at the turn's deadline
    study.play_turn(sid, timeout=True)
    clock.t += 1.0 + 30  # the robot's answer shown after 1 s, then 30 s without a move
    late = study.play_turn(sid, "orange", "A").turn  # arrives too late: a pass, the move is ignored
    assert [(t["human_action"], t["timed_out"], t["human_duration_s"]) for t in study.store.turns(sid)] == [
        ("w", 1, 20.0), ("w", 1, 20.0)]
    assert late["cube"] is None


def test_the_paper_protocol_is_two_training_puzzles_then_three_of_the_five(study):
    p = study.create_participant(StudySettings(), seed=7)
    ids = [s["puzzle_id"] for s in p["sessions"]]
    assert ids[:2] == ["training-1", "training-2"]
    assert len(set(ids[2:])) == 3 and set(ids[2:]) <= {f"puzzle-{k}" for k in range(1, 6)}
    assert [s["kind"] for s in p["sessions"]] == ["training"] * 2 + ["study"] * 3
    assert study.protocol(seed=7) == ids
    draws = {tuple(study.protocol(seed=s)[2:]) for s in range(30)}
    assert len(draws) > 5


def test_sessions_are_played_in_protocol_order(study):
    p = study.create_participant(StudySettings(), ["training-1", "puzzle-2"])
    with pytest.raises(SessionStateError, match="comes after"):
        study.start(p["sessions"][1]["id"])


def test_a_finished_session_and_a_wrong_turn_number_change_nothing(study):
    _, sid = one_session(study)
    with pytest.raises(SessionStateError, match="turn 3 does not follow"):
        study.play_turn(sid, "blue", "A", expected_turn=3)
    with pytest.raises(InvalidMoveError):
        study.play_turn(sid, "red", "A")
    assert study.store.turns(sid) == []
    for cube, slot in TABLE3_MOVES:
        study.play_turn(sid, cube, slot)
        study.clock.t += 1.0  # the robot's answer shows for 1 s
    with pytest.raises(SessionStateError, match="is finished"):
        study.play_turn(sid, timeout=True)
    assert len(study.store.turns(sid)) == 3


def test_a_session_survives_reopening_the_file_and_resumes(tmp_path, clock):
    path = tmp_path / "study.sqlite"
    first = Study(StudyStore(path), PUZZLES, clock)
    _, sid = one_session(first)
    first.play_turn(sid, "blue", "A")
    # no close(): as after a crash, a second process opens the same file
    second = Study(StudyStore(path), PUZZLES, clock)
    assert second.store.journal_mode == "wal"
    clock.t += 1.0 + 6  # the answer showed after 1 s; the restart took 6 s of the 20 s turn
    state = second.resume(sid)
    assert state["next_turn"] == 2 and state["status"] == "active" and state["resumes"] == 1
    assert state["turn_time_left_s"] == pytest.approx(14.0)  # the deadline is the server's: a restart keeps it
    clock.t += 3
    assert second.resume(sid)["turn_time_left_s"] == pytest.approx(11.0)  # and so does a reload
    second.play_turn(sid, "orange", "A")
    clock.t += 1.0
    second.play_turn(sid, "blue", "B")
    assert compare_session(second.store.session(sid), second.store.turns(sid)).measured.total_time_s == 140.0
    # a turn whose deadline passed while the server was down is a pass when the page says so
    other = second.create_participant(StudySettings(robot_delay_s=0.0), ["puzzle-2"])["sessions"][0]["id"]
    second.start(other)
    clock.t += 3600
    assert second.resume(other)["turn_time_left_s"] == 0.0
    assert second.play_turn(other, "orange", "A").turn["human_action"] == "w"


def test_c3_records_t_c1_and_t_c2_and_decides_like_the_assembly_robot(study):
    setting = RobotSetting.build("C3", "20,0,20", "60,20,60", 0.8, 0.1)
    _, sid = one_session(study, "puzzle-3", StudySettings(setting))
    study.clock.t += 20
    study.play_turn(sid, timeout=True)
    t = study.store.turns(sid)[0]
    expected = robot("C3", Durations((20, 0, 20), (60, 20, 60)), setting.model).decide("w")
    assert (t["robot_action"], t["t_c1"], t["t_c2"]) == (expected.robot_action, expected.t_c1, expected.t_c2)
    with pytest.raises(HrcoptError, match="reads t_C1, t_C2"):
        RobotSetting.build("C3")


def test_unknown_participant_and_session_are_not_found(study):
    with pytest.raises(SessionNotFoundError):
        study.participant("P-NOPE")
    with pytest.raises(SessionNotFoundError):
        study.session_for("S-NOPE", "key")


def test_concurrent_requests_for_the_same_turn_record_it_once(study):
    """Eight copies of a request (a page retrying) record one turn and all get its answer;
    a different move for the turn already recorded is refused."""
    import threading

    _, sid = one_session(study)
    outcomes: list = []
    barrier = threading.Barrier(8)

    def post(cube: str, slot: str) -> None:
        barrier.wait()
        try:
            r = study.play_turn(sid, cube, slot, expected_turn=1)
            outcomes.append((r.turn["k"], r.turn["cube"], r.turn["robot_says"], r.replayed))
        except SessionStateError as exc:
            outcomes.append(str(exc))

    threads = [threading.Thread(target=post, args=("blue", "A")) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(outcomes, key=str) == [(1, "blue", "Take the blue cube off slot A.", False)] + [
        (1, "blue", "Take the blue cube off slot A.", True)] * 7
    assert len(study.store.turns(sid)) == 1
    with pytest.raises(SessionStateError, match="turn 1 .* already recorded with another move"):
        study.play_turn(sid, "orange", "A", expected_turn=1)
    with pytest.raises(SessionStateError, match="already recorded with another move"):
        study.play_turn(sid, expected_turn=1)  # a pass is another move
    assert len(study.store.turns(sid)) == 1


@settings(max_examples=60, deadline=None)
@given(case=st.sampled_from(["C1", "C2"]), puzzle=st.sampled_from(sorted(PUZZLES)), data=st.data())
def test_recorded_sessions_agree_with_the_assembly_replay(case, puzzle, data):
    """Whatever the participant does, the recorded iterations are replay()'s for the same human
    actions and puzzle size, the session ends exactly when the board is complete, and the
    deduced C1 run of a measured C2 session needs no more iterations and no assumed action
    (C1 places at least as many cubes as C2 after every human action)."""
    study = Study(StudyStore(":memory:"), PUZZLES, Clock())
    p = study.create_participant(StudySettings(RobotSetting.build(case), robot_delay_s=0), [puzzle])
    sid = p["sessions"][0]["id"]
    study.start(sid)
    for _ in range(40):
        state = study.state(sid)
        if state["status"] == "finished":
            break
        board = state["board"]
        moves = [None] + [(c, s) for c in board["free_cubes"] for s in board["empty_slots"]]
        move = data.draw(st.sampled_from(moves))
        study.play_turn(sid, *(move or (None, None)))
    session = study.store.session(sid)
    if session["status"] != "finished":
        return
    turns = study.store.turns(sid)
    c = compare_session(session, turns)
    assert c.replay_agrees
    assert json.loads(session["board"]) and turns[-1]["placed_after"] == PUZZLES[puzzle].size
    assert c.measured.total_time_s == sum(t["iteration_time_s"] for t in turns)
    if case == "C2":
        assert len(c.deduced.iterations) <= len(c.measured.iterations) and c.deduced.assumed_actions == 0

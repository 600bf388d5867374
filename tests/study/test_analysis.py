"""Table 3 and Figure 5 (Sec. 5.3.3): a puzzle session measured under one metric set and deduced
under the other, the mean and population std per puzzle; the same comparison for a scenario
task's sessions: the recorded human actions played again in the task under the other metric
set, with the file's durations, continued with the human's good action when they run out."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrcopt.errors import HrcoptError
from hrcopt.report.study import session_rows, table3_markdown
from hrcopt.scenario import load_scenario
from hrcopt.study import RobotSetting, Study, StudySettings, StudyStore
from hrcopt.study.analysis import compare_session, compare_study, puzzle_times
from hrcopt.study.plays import TaskSetting
from tests.study.helpers import TABLE3_MOVES, one_session, play_moves

HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


@pytest.fixture(scope="module", autouse=True)
def handover():
    load_scenario(HANDOVER)  # registers its task


def played(study: Study, metrics: str, actions: list[str]) -> str:
    sid = study.create_participant(StudySettings(TaskSetting("handover", metrics), 20, 0), sessions=1)["sessions"][0]["id"]
    study.start(sid)
    for a in actions:
        study.play_turn(sid, action=a)
    return sid


def test_a_session_under_fast_against_the_state_of_the_art():
    """The worker drops a part, fastens, waits, fastens. Under "fast" (Eq. 13) the cobot fixes
    the drop (10 s + 15 s), then waits while the faster worker fastens (10 s), fastens on the
    wait (0 s + 25 s) and lets the worker fasten the last part (10 s): 70 s.
    C1 (R = 1) helps whenever it can: fix (25 s), fasten + help (35 s), wait + help (25 s), and
    the third part is done after three iterations: 85 s, without the fourth recorded action."""
    study = Study(StudyStore(":memory:"), {})
    sid = played(study, "fast", ["drop", "fasten", "wait", "fasten"])
    c = compare_session(study.store.session(sid), study.store.turns(sid))
    assert c.replay_agrees and (c.task, c.cubes, c.human_actions) == ("handover", 3, "drop fasten wait fasten")
    assert [(i.human, i.robot, i.time) for i in c.measured.iterations] == [
        ("drop", "fix", 25.0), ("fasten", "wait", 10.0), ("wait", "help", 25.0), ("fasten", None, 10.0)]
    assert (c.deduced.case, c.deduced.assumed_actions) == ("C1", 0)
    assert [(i.human, i.robot, i.time) for i in c.deduced.iterations] == [
        ("drop", "fix", 25.0), ("fasten", "help", 35.0), ("wait", "help", 25.0)]
    assert (c.measured.total_time_s, c.deduced.total_time_s) == (70.0, 85.0)
    assert compare_session(study.store.session(sid), study.store.turns(sid), "plain").deduced.total_time_s == 85.0  # the file's C1
    text = table3_markdown(c)
    assert "(P-" in text and "task handover, 3 units" in text and "| fast | Human actions | drop | fasten | wait | fasten | |" in text


def test_a_deduced_robot_that_does_less_gets_good_actions_after_the_recorded_ones():
    """Measured under C1: fasten + help (35 s), fasten (10 s): 45 s in two actions. Under "fast"
    the cobot waits after each fasten, so the two recorded actions leave a part: the worker's
    good action (fasten, the one that completes a unit) is assumed once: 3 x 10 s."""
    study = Study(StudyStore(":memory:"), {})
    sid = played(study, "C1", ["fasten", "fasten"])
    c = compare_session(study.store.session(sid), study.store.turns(sid), "fast")
    assert c.measured.total_time_s == 45.0
    assert [(i.human, i.robot, i.time) for i in c.deduced.iterations] == [
        ("fasten", "wait", 10.0), ("fasten", "wait", 10.0), ("fasten", None, 10.0)]
    assert c.deduced.assumed_actions == 1
    assert session_rows([c])[0]["deduced_assumed_actions"] == 1


def test_figure5_groups_a_tasks_sessions_and_an_unknown_metric_set_is_named():
    study = Study(StudyStore(":memory:"), {})
    for actions in (["fasten", "fasten", "fasten"], ["wait", "fasten", "wait"]):
        played(study, "fast", actions)
    comparisons = compare_study(study.store)
    # fast: 3 x 10 s; wait + help 25, fasten + wait 10, wait + help 25. C1: 35 + 10; 25 + 35
    assert [(c.measured.total_time_s, c.deduced.total_time_s) for c in comparisons] == [(30.0, 45.0), (60.0, 60.0)]
    (times,) = puzzle_times(comparisons)
    assert (times.puzzle_id, times.sessions, times.measured_mean_s, times.measured_std_s) == ("handover", 2, 45.0, 15.0)
    assert (times.deduced_case, times.deduced_mean_s, times.deduced_std_s) == ("C1", 52.5, 7.5)
    with pytest.raises(HrcoptError, match="unknown metric set 'nope'"):
        compare_study(study.store, "nope")


def test_deduced_c2_from_a_measured_c1_session_assumes_good_actions_when_it_needs_more(study):
    _, sid = one_session(study, "puzzle-2", StudySettings(RobotSetting.build("C1")))
    study.play_turn(sid, "orange", "A")  # g, then the C1 robot places blue: done in one iteration
    c = compare_session(study.store.session(sid), study.store.turns(sid))
    assert (c.measured.case, c.measured.total_time_s) == ("C1", 80.0)
    assert (c.deduced.case, c.deduced.assumed_actions, c.deduced.total_time_s) == ("C2", 1, 60.0)


def test_figure5_mean_and_population_std_per_puzzle(study, clock):
    for moves in (TABLE3_MOVES, [("orange", "A"), ("blue", "B")]):
        _, sid = one_session(study)
        play_moves(study, sid, moves)
    _, unfinished = one_session(study)  # not in the report
    times = puzzle_times(compare_study(study.store))
    assert len(times) == 1
    t = times[0]
    # measured C2: 140 and g,g = 40 + 20 = 60; deduced C1: 160 and g -> g = 80
    assert (t.sessions, t.measured_mean_s, t.measured_std_s) == (2, 100.0, 40.0)
    assert (t.deduced_mean_s, t.deduced_std_s) == (120.0, 40.0)

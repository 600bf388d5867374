"""The analysis of Table 3 / Figure 5 against the paper's numbers, and the study's decisions."""

from __future__ import annotations

from hrcopt.study import RobotSetting, StudySettings
from hrcopt.study.analysis import compare_session, compare_study, puzzle_times
from hrcopt.study.decisions import decide
from hrcopt.tasks.assembly import Durations, robot
from tests.study.conftest import clock, study  # noqa: F401 - the study fixtures
from tests.study.helpers import TABLE3_MOVES, one_session


def test_decide_matches_the_assembly_robot_for_every_case_and_action():
    for case in ("C1", "C2"):
        agent = robot(case, Durations((20, 0, 20), (60, 20, 60)))
        for h in "gwb":
            assert decide(case, h) == agent.decide(h)
    assert decide("C2", "g").robot_action == "w" and decide("C1", "g").robot_action == "g"


def test_deduced_c2_from_a_measured_c1_session_assumes_good_actions_when_it_needs_more(study):
    _, sid = one_session(study, "puzzle-2", StudySettings(RobotSetting.build("C1")))
    study.play_turn(sid, "orange", "A")  # g, then the C1 robot places blue: done in one iteration
    c = compare_session(study.store.session(sid), study.store.turns(sid))
    assert (c.measured.case, c.measured.total_time_s) == ("C1", 80.0)
    assert (c.deduced.case, c.deduced.assumed_actions, c.deduced.total_time_s) == ("C2", 1, 60.0)


def test_figure5_mean_and_population_std_per_puzzle(study, clock):
    for moves in (TABLE3_MOVES, [("orange", "A"), ("blue", "B")]):
        _, sid = one_session(study)
        for cube, slot in moves:
            study.play_turn(sid, cube, slot)
    _, unfinished = one_session(study)  # not in the report
    times = puzzle_times(compare_study(study.store))
    assert len(times) == 1
    t = times[0]
    # measured C2: 140 and g,g = 40 + 20 = 60; deduced C1: 160 and g -> g = 80
    assert (t.sessions, t.measured_mean_s, t.measured_std_s) == (2, 100.0, 40.0)
    assert (t.deduced_mean_s, t.deduced_std_s) == (120.0, 40.0)

"""The study's robot (:mod:`hrcopt.study.decisions`): the assembly robot's decision for every case and
human action, and the one of the metric set registered under the case's name now."""

from __future__ import annotations

import pytest

from hrcopt.core import MetricSet
from hrcopt.metrics import C1, C2, METRIC_SETS, register_metric_set
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS, RobotSetting, decide
from hrcopt.tasks.assembly import Durations, robot


@pytest.fixture
def mine():
    """A metric set 'mine' that is C1's terms; removed afterwards."""
    register_metric_set(MetricSet("mine", C1.terms))
    yield "mine"
    METRIC_SETS.unregister("mine") if "mine" in METRIC_SETS else None


def test_re_registering_a_metric_set_gives_the_new_sets_answer(mine):
    c1 = robot(C1, PAPER_STUDY_DURATIONS).decide("g").robot_action
    c2 = robot(C2, PAPER_STUDY_DURATIONS).decide("g").robot_action
    assert (c1, c2) == ("g", "w")  # Sec. 5.2: the slower robot places a cube under C1, waits under C2
    setting = RobotSetting.build(mine)
    assert setting.decide("g").robot_action == decide(mine, "g").robot_action == c1
    register_metric_set(MetricSet("mine", C2.terms), replace=True)
    assert decide(mine, "g").robot_action == c2
    assert RobotSetting.build(mine).decide("g").robot_action == c2
    assert setting.decide("g").robot_action == c2  # a setting names its case: the set registered now


def test_decide_matches_the_assembly_robot_for_every_case_and_action():
    for case in ("C1", "C2"):
        agent = robot(case, Durations((20, 0, 20), (60, 20, 60)))
        for h in "gwb":
            assert decide(case, h) == agent.decide(h)
    assert decide("C2", "g").robot_action == "w" and decide("C1", "g").robot_action == "g"

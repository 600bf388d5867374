"""The study's decisions (:mod:`hrcopt.study.decisions`): the assembly robot's."""

from __future__ import annotations

from hrcopt.study.decisions import decide
from hrcopt.tasks.assembly import Durations, robot


def test_decide_matches_the_assembly_robot_for_every_case_and_action():
    for case in ("C1", "C2"):
        agent = robot(case, Durations((20, 0, 20), (60, 20, 60)))
        for h in "gwb":
            assert decide(case, h) == agent.decide(h)
    assert decide("C2", "g").robot_action == "w" and decide("C1", "g").robot_action == "g"

"""The sim robot carries out the loop's decisions in the scene (A_{r,g} places the named cube in
the named slot, A_{r,c} takes the wrong cube back to where it stood beside the board, A_{r,w}
moves nothing), each taking t_{A_r} of the session's durations on the simulation's clock
(Sec. 5.3: 60, 20 and 60 s); the human's completing move leaves the robot idle."""

from __future__ import annotations

import io

import pytest

from hrcopt.lab.robot import SimRobot
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import Decision
from hrcopt.study.simulate import CLOCK_START
from hrcopt.tasks.assembly.rules import Durations


def _decision(robot_action, cube=None, slot=None) -> Decision:
    return Decision("S-1", 1, "b", False, robot_action, "what the robot says", robot_cube=cube, robot_slot=slot)


def test_each_robot_action_moves_what_it_names_and_takes_its_time(scene_of_puzzle_two, puzzles):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    out = io.StringIO()
    robot = SimRobot(sim, Durations((20.0, 0.0, 20.0), (60.0, 20.0, 60.0)), out)
    home = sim.position_mm("orange")
    robot.act(_decision("g", "orange", "A"))
    assert sim.board().by_slot == {"A": "orange"} and sim.clock() - CLOCK_START == 60.0
    robot.act(_decision("w"))
    assert sim.board().by_slot == {"A": "orange"} and sim.clock() - CLOCK_START == 80.0
    robot.act(_decision("c", "orange", "A"))
    assert sim.board().by_slot == {} and sim.position_mm("orange")[:2] == pytest.approx(home[:2], abs=0.5)
    assert sim.clock() - CLOCK_START == 140.0
    robot.act(_decision(None))
    assert sim.clock() - CLOCK_START == 140.0
    assert out.getvalue().count("robot says: what the robot says") == 4

"""The lab's participants: a script's actions made on the board as it stands (g into the cube's
own slot, b into another, w nothing), each taking t_{A_h}; a script that is not g, w, b, or that
ends before the puzzle, is refused; a human model's move that takes longer than the turn limit
and the server's grace is not made, and the turn ends at the limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.humans.population import LognormalDuration
from hrcopt.lab.participant import ModelParticipant, ScriptedParticipant
from hrcopt.lab.simulation import LabSimulation
from hrcopt.robot.loop import RobotLoopError
from hrcopt.study.simulate import CLOCK_START
from hrcopt.tasks.assembly.rules import Durations

PAPER = Durations((20.0, 0.0, 20.0), (60.0, 20.0, 60.0))


def test_a_script_is_played_on_the_board_as_it_stands(scene_of_puzzle_two, puzzles):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    human = ScriptedParticipant(sim, "bwg", PAPER, np.random.default_rng(0))
    assert human.end_turn(20.0) and sim.board().by_slot == {"B": "orange"}  # b: the orange cube into blue's slot
    assert human.end_turn(20.0) and sim.board().by_slot == {"B": "orange"} and sim.clock() - CLOCK_START == 20.0  # w: 0 s
    with pytest.raises(RobotLoopError, match="no good move is possible"):
        human.end_turn(20.0)  # g: blue's slot is taken, orange is placed
    with pytest.raises(RobotLoopError, match="got 'x'"):
        ScriptedParticipant(sim, "gx", PAPER, np.random.default_rng(0))
    done = ScriptedParticipant(sim, "", PAPER, np.random.default_rng(0))
    with pytest.raises(RobotLoopError, match="the participant's script ended after 0 actions"):
        done.end_turn(20.0)


def test_a_model_participant_too_slow_for_the_turn_limit_makes_no_move(scene_of_puzzle_two, puzzles):
    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    slow = {a: LognormalDuration(math.log(40.0), 0.01) for a in "gwb"}
    human = ModelParticipant(sim, {"g": 1.0, "w": 0.0, "b": 0.0}, slow, np.random.default_rng(1), np.random.default_rng(2))
    assert not human.end_turn(20.0)
    assert sim.board().by_slot == {} and sim.clock() - CLOCK_START == 20.0 and human.played == ["w"]
    quick = {a: LognormalDuration(math.log(21.0), 0.01) for a in "gwb"}  # within the 2 s of grace: made
    human = ModelParticipant(sim, {"g": 1.0, "w": 0.0, "b": 0.0}, quick, np.random.default_rng(1), np.random.default_rng(2))
    assert human.end_turn(20.0) and len(sim.board().by_slot) == 1 and human.played == ["g"]

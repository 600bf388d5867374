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


@pytest.mark.slow
def test_the_hand_hides_what_it_covers_and_the_settle_rule_waits_until_it_is_gone(scene_of_puzzle_two, puzzles, visible_bodies):
    """A participant's move (the blue cube into slot B, 6.25 s) seen from the robot's camera every
    half second along the hand's path: the hand in view reaching, carrying the cube, covering it;
    the perceiver unsure of each frame in which the hand hides a marker, and of each in which it
    holds the cube over the board (hidden, or its marker measuring larger: nearer the camera),
    never confidently wrong. The turn ends as the hand
    lets go, its hand over the cube: the loop's settle rule waits for three frames over a second
    that agree, exact, and settles on the board as it lies, once the hand has gone back."""
    from hrcopt.robot.perception import MIN_FRAMES, CameraCalibration, Perceiver, Settling

    sim = LabSimulation(scene_of_puzzle_two, puzzles["puzzle-2"])
    view = sim.camera()
    perceiver = Perceiver(sim.layout, CameraCalibration.load(scene_of_puzzle_two.parent / "robot.calibration.json"))
    seen = []

    def watch(t: float) -> None:
        state = perceiver.perceive(view.capture())
        x, y, z = sim.position_mm("blue")
        over_board = z > sim.layout.cube_mm / 2 + 1.0 and sim.layout.on_working_area(x, y)
        seen.append((state, sim.board().by_slot, "hand" in visible_bodies(sim), over_board))

    fixed = {a: LognormalDuration(math.log(6.25), 1e-6) for a in "gwb"}
    human = ModelParticipant(sim, {"g": 1.0, "w": 0.0, "b": 0.0}, fixed, np.random.default_rng(1), np.random.default_rng(1), watch=watch)
    assert human.end_turn(20.0) and human.played == ["g"]
    assert len(seen) == 12  # every 0.5 s counted back from the let-go, 6.25 s into the move
    assert all(state.by_slot == truth for state, truth, _, _ in seen if state.exact)  # never confidently wrong
    carried = [state for state, _, _, over_board in seen if over_board]
    assert len(carried) >= 3 and not any(state.exact for state in carried)  # a cube held over the board: unsure, hidden or held
    assert any(hand and state.unseen for state, _, hand, _ in seen)  # the hand in view hides a cube's marker
    assert any(hand and state.exact for state, _, hand, _ in seen)  # ... or is not in the way
    settling, looks = Settling(), []
    while (settled := settling.add(state := perceiver.perceive(view.capture()), sim.clock())) is None:
        looks.append((state.exact, "hand" in visible_bodies(sim)))
        human.carry_on(0.5)
    assert looks[0] == (False, True)  # as it lets go the hand covers the cube's marker
    assert len(looks) + 1 > MIN_FRAMES and settled.by_slot == sim.board().by_slot == {"B": "blue"}
    assert "hand" not in visible_bodies(sim)
    x, y, _ = sim.position_mm("blue")
    blue = next(s for s in settled.sightings if s.cube == "blue")
    assert math.dist((blue.x_mm, blue.y_mm), (x, y)) < 1.5  # where physics left it

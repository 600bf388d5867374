"""The puzzle's move rules (Sec. 5.1.3, Eq. 10) on plain boards: a cube in its solution slot is
g, elsewhere b, nothing changed is w; taking off, moving or placing two cubes is not a move; the
study's board and the robot's camera classify by these same functions."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrcopt.study.puzzles import load_puzzles
from hrcopt.tasks.assembly.moves import InvalidMoveError, identify_move, placement

# puzzle one of the study: red -> C, blue -> A, green -> B
SOLUTION = {"red": "C", "blue": "A", "green": "B"}
SLOTS = ("A", "B", "C")


def test_a_cube_in_its_solution_slot_is_good_anywhere_else_bad():
    assert placement(SOLUTION, SLOTS, {}, "red", "C") == "g"
    assert placement(SOLUTION, SLOTS, {"A": "blue"}, "red", "B") == "b"


def test_a_placed_cube_or_a_taken_slot_is_refused_naming_what_is_free():
    with pytest.raises(InvalidMoveError, match="cube 'blue' is already on the board; free cubes: red, green"):
        placement(SOLUTION, SLOTS, {"A": "blue"}, "blue", "B")
    with pytest.raises(InvalidMoveError, match="slot 'A' is taken; empty slots: B, C"):
        placement(SOLUTION, SLOTS, {"A": "blue"}, "red", "A")


def test_two_boards_give_the_human_action_or_why_it_is_not_a_move():
    before = {"A": "blue"}
    assert identify_move(SOLUTION, SLOTS, before, before).action == "w"
    good = identify_move(SOLUTION, SLOTS, before, {"A": "blue", "C": "red"})
    assert (good.action, good.cube, good.slot, good.legal) == ("g", "red", "C", True)
    assert identify_move(SOLUTION, SLOTS, before, {"A": "blue", "C": "green"}).action == "b"
    reasons = {
        "cube blue was taken off slot A": {},
        "cube blue was moved from slot A to slot B": {"B": "blue"},
        "2 cubes were placed (red in C, green in B); a turn places one": {"A": "blue", "C": "red", "B": "green"},
    }
    for reason, after in reasons.items():
        move = identify_move(SOLUTION, SLOTS, before, after)
        assert move.action == "illegal" and reason in move.reason and not move.legal


PUZZLES = load_puzzles()


@given(st.sampled_from(sorted(PUZZLES)), st.data())
def test_the_study_board_and_two_boards_seen_classify_every_move_alike(puzzle_id, data):
    """PuzzleBoard.classify (a move the participant asks for) and identify_move (the board
    before and after, as the camera sees them) give the same action for every legal move."""
    puzzle = PUZZLES[puzzle_id]
    board = puzzle.empty_board()
    for _ in range(data.draw(st.integers(0, puzzle.size - 1))):
        board = board.place(data.draw(st.sampled_from(board.free_cubes)), data.draw(st.sampled_from(board.empty_slots)))
    cube, slot = data.draw(st.sampled_from(board.free_cubes)), data.draw(st.sampled_from(board.empty_slots))
    seen = identify_move({c.name: c.slot for c in puzzle.cubes}, puzzle.slots, board.by_slot, board.place(cube, slot).by_slot)
    assert (seen.action, seen.cube, seen.slot) == (board.classify(cube, slot), cube, slot)
    assert seen.action == ("g" if puzzle.cube(cube).slot == slot else "b")

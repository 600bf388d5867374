"""The puzzles of the real experiment: the shipped files, the move rules, and the agreement of
the concrete board with the assembly task's abstract Board (placed cubes, a wrong cube)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.study.puzzles import Cube, InvalidMoveError, Puzzle, load_puzzle, load_puzzles
from hrcopt.tasks.assembly import AssemblyTask, Durations

PUZZLES = load_puzzles()


def test_five_study_puzzles_of_two_to_five_cubes_and_two_training_puzzles():
    study = [p for p in PUZZLES.values() if p.kind == "study"]
    training = [p for p in PUZZLES.values() if p.kind == "training"]
    assert len(study) == 5 and len(training) == 2
    assert {p.size for p in study} == {2, 3, 4, 5}
    assert PUZZLES["puzzle-2"].size == 2  # the puzzle of Figure 3 and Table 3


def test_a_move_is_good_in_the_solution_slot_bad_elsewhere_and_a_pass_is_a_wait():
    board = PUZZLES["puzzle-2"].empty_board()  # orange -> A, blue -> B
    assert board.classify("orange", "A") == "g"
    assert board.classify("blue", "A") == "b"
    assert board.classify(None, None) == "w"


@pytest.mark.parametrize("cube, slot, message", [
    ("red", "A", "unknown cube 'red'"),
    ("orange", "Z", "unknown slot 'Z'"),
    ("orange", None, "needs both a cube and a slot"),
])
def test_impossible_moves_are_refused_with_a_message_naming_the_value(cube, slot, message):
    with pytest.raises(InvalidMoveError, match=message):
        PUZZLES["puzzle-2"].empty_board().classify(cube, slot)


def test_a_placed_cube_and_a_taken_slot_are_refused():
    board = PUZZLES["puzzle-2"].empty_board().place("blue", "A")
    with pytest.raises(InvalidMoveError, match="already on the board"):
        board.classify("blue", "B")
    with pytest.raises(InvalidMoveError, match="slot 'A' is taken"):
        board.classify("orange", "A")


def test_the_robot_names_the_wrong_cube_to_take_off_and_a_cube_with_its_slot():
    board = PUZZLES["puzzle-2"].empty_board().place("blue", "A")
    c = board.robot_move("c")
    assert (c.cube, c.slot, c.says) == ("blue", "A", "Take the blue cube off slot A.")
    assert board.after_robot(c).positions == ()
    g = PUZZLES["puzzle-2"].empty_board().robot_move("g")
    assert (g.cube, g.slot, g.says) == ("orange", "A", "Put the orange cube in slot A.")
    assert PUZZLES["puzzle-2"].empty_board().robot_move("w").says == "I pass my turn."


def test_a_bad_puzzle_file_names_the_file_and_the_problem(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('id = "x"\nslots = ["A", "B"]\n[[cube]]\nname = "red"\nslot = "A"\n')
    with pytest.raises(ScenarioError, match="broken.toml.*as many cubes as slots"):
        load_puzzle(path)
    path.write_text('id = "x"\nslots = ["A", "B"]\n[[cube]]\nname = "red"\nslot = "A"\n[[cube]]\nname = "blue"\nslot = "A"\n')
    with pytest.raises(ScenarioError, match="one cube in each slot"):
        load_puzzle(path)
    path.write_text("id = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_puzzle(path)


def test_a_user_directory_adds_puzzles_and_replaces_by_id(tmp_path):
    (tmp_path / "mine.toml").write_text('id = "puzzle-2"\nname = "Mine"\nslots = ["X"]\n[[cube]]\nname = "red"\nslot = "X"\n')
    found = load_puzzles(tmp_path)
    assert found["puzzle-2"].name == "Mine" and found["puzzle-2"].size == 1
    assert len(found) == len(PUZZLES)
    with pytest.raises(HrcoptError, match="does not exist"):
        load_puzzles(tmp_path / "missing")


def test_cube_and_slot_names_are_checked():
    with pytest.raises(ScenarioError, match="slot and cube names"):
        Puzzle("p", "p", "study", ("A B",), (Cube("red", "A B"),))


@settings(max_examples=200, deadline=None)
@given(puzzle=st.sampled_from(sorted(PUZZLES)), data=st.data())
def test_the_concrete_board_follows_the_abstract_board_of_the_assembly_task(puzzle, data):
    """Whatever the human's legal moves and the robot's actions, the concrete board's counts are
    those of hrcopt.tasks.assembly.Board after the same abstract actions, and on a board without
    a wrong cube the human's legal actions are the real puzzle's task's (no error on the last
    empty slot)."""
    board = PUZZLES[puzzle].empty_board()
    task = AssemblyTask(Durations(), PUZZLES[puzzle].size, "deferred", last_slot_errors=False)
    abstract = task.initial_state()
    for _ in range(12):
        if board.complete:
            break
        if not board.wrong:
            assert set(board.human_actions()) == set(abstract.legal_actions(0))
        options = [(c, s) for c in board.free_cubes for s in board.empty_slots]
        move = data.draw(st.sampled_from([None, *options]))
        human = board.classify(*(move or (None, None)))
        if move:
            board = board.place(*move)
        abstract = abstract.apply(0, human)
        assert board.abstract(task) == abstract
        if board.complete:
            break
        if board.wrong:
            action = "c"  # every case corrects an error (Sec. 5.2, 5.3.2)
        else:
            action = data.draw(st.sampled_from(["g", "w"]))
        board = board.after_robot(board.robot_move(action))
        abstract = abstract.apply(1, action)
        assert board.abstract(task) == abstract


def test_slots_as_tables_give_board_positions_and_round_trip_through_the_stored_definition():
    puzzle = PUZZLES["puzzle-2"]
    assert puzzle.slots == ("A", "B")
    assert puzzle.slot_positions == ((85.0, 70.0), (145.0, 70.0))
    assert dict(puzzle.board) == {"width_mm": 230.0, "height_mm": 140.0}
    stored = puzzle.as_dict()
    assert stored["slot_positions"] == {"A": [85.0, 70.0], "B": [145.0, 70.0]}
    assert Puzzle.from_dict(stored) == puzzle


def test_a_plain_list_of_slot_names_still_reads_without_positions(tmp_path):
    path = tmp_path / "plain.toml"
    path.write_text('id = "plain"\nslots = ["A"]\n[[cube]]\nname = "red"\nslot = "A"\n')
    puzzle = load_puzzle(path)
    assert puzzle.slots == ("A",) and puzzle.slot_positions is None and "slot_positions" not in puzzle.as_dict()


@pytest.mark.parametrize("slots, message", [
    ('[[slots]]\nname = "A"\nx_mm = 10\n', "needs name, x_mm and y_mm.*lacks y_mm"),
    ('[[slots]]\nname = "A"\nx_mm = 10\ny_mm = "far"\n', "slot 'A' y_mm must be a number, got 'far'"),
    ('[[slots]]\nname = "A"\nx_mm = 10\ny_mm = nan\n', "finite numbers"),
])
def test_a_bad_slot_table_names_the_slot_and_the_key(tmp_path, slots, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'id = "bad"\n{slots}[[cube]]\nname = "red"\nslot = "A"\n')
    with pytest.raises(ScenarioError, match=message):
        load_puzzle(path)

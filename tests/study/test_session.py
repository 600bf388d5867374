"""The session code's own helpers: a session's puzzle read once per definition (and the same as
reading it afresh), and the participant's view, which drops the condition at any depth."""

from __future__ import annotations

import json

from hrcopt.study import load_puzzles
from hrcopt.study.puzzles import Puzzle
from hrcopt.study.session import EXPERIMENTER_ONLY, Study, participant_view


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

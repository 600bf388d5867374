"""A study's protocol (Sec. 5.3.1): the bundled file is the paper's (two training puzzles, three
of the five study puzzles), each participant plays the drawn puzzles under every condition in a
counterbalanced order, the simulated study records each session's condition and the robot of
that condition (C1: g after a good move, C2: a pass, Eq. 13), and a bad file is refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.errors import HrcoptError, ScenarioError
from hrcopt.humans.population import LognormalDuration, PopulationModel
from hrcopt.study import StudyStore
from hrcopt.study.protocol import PAPER_PROTOCOL, StudyProtocol, load_protocol
from hrcopt.study.puzzles import load_puzzles
from hrcopt.study.simulate import simulate_study

POP = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.5, 2.0]]), {a: LognormalDuration(math.log(6.0), 0.3) for a in "gwb"})


def test_the_paper_protocol_plays_three_of_the_five_study_puzzles_under_c2_and_c1_after_the_training():
    assert PAPER_PROTOCOL.training == ("training-1", "training-2")
    assert PAPER_PROTOCOL.puzzles == tuple(f"puzzle-{k}" for k in range(1, 6)) and PAPER_PROTOCOL.drawn == 3
    assert PAPER_PROTOCOL.conditions == ("C2", "C1") and PAPER_PROTOCOL.sessions == 2 + 3 * 2
    puzzles = load_puzzles()
    first, second = PAPER_PROTOCOL.plan(puzzles, 0, seed=7), PAPER_PROTOCOL.plan(puzzles, 1, seed=7)
    assert first[:2] == [("training-1", "C2"), ("training-2", "C2")] and second[:2] == [("training-1", "C1"), ("training-2", "C1")]
    drawn = [p for p, _ in first[2:5]]
    assert len(set(drawn)) == 3 and set(drawn) <= set(PAPER_PROTOCOL.puzzles)
    assert first[2:] == [(p, "C2") for p in drawn] + [(p, "C1") for p in drawn]  # the same puzzles under each condition
    assert second[2:] == [(p, "C1") for p in drawn] + [(p, "C2") for p in drawn]  # the other order
    assert PAPER_PROTOCOL.under("C1").plan(puzzles, 1, seed=7) == [("training-1", "C1"), ("training-2", "C1"),
                                                                   *[(p, "C1") for p in drawn]]


def test_a_simulated_study_records_each_sessions_condition_and_its_robot():
    store = StudyStore(":memory:")
    people = simulate_study(store, POP, 3, seed=4, protocol=PAPER_PROTOCOL)
    sessions = store.sessions()
    assert len(people) == 3 and len(sessions) == 3 * 8 and {s["status"] for s in sessions} == {"finished"}
    by_participant = [[s for s in sessions if s["participant_id"] == p.id] for p in people]
    firsts = [ss[0]["case_name"] for ss in by_participant]
    assert firsts == ["C2", "C1", "C2"]  # counterbalanced
    for ss in by_participant:
        study = [s for s in ss if s["kind"] == "study"]
        assert [s["case_name"] for s in study] == [ss[0]["case_name"]] * 3 + [{"C1": "C2", "C2": "C1"}[ss[0]["case_name"]]] * 3
        assert [s["puzzle_id"] for s in study[:3]] == [s["puzzle_id"] for s in study[3:]]
    reactions = {(s["case_name"], t["human_action"], t["robot_action"]) for s in sessions for t in store.turns(s["id"])
                 if t["robot_action"] is not None}
    assert {(case, h): r for case, h, r in reactions} == {("C1", "g"): "g", ("C1", "w"): "g", ("C1", "b"): "c",
                                                          ("C2", "g"): "w", ("C2", "w"): "g", ("C2", "b"): "c"}
    # a study added to goes on with the counterbalancing: its 4th participant starts with C1
    simulate_study(store, POP, 1, seed=5, protocol=PAPER_PROTOCOL)
    assert store.sessions()[-1]["case_name"] == "C2" and store.sessions()[-8]["case_name"] == "C1"


def test_the_protocol_or_the_case_says_the_robot_not_both():
    with pytest.raises(HrcoptError, match="protocol's conditions"):
        simulate_study(StudyStore(":memory:"), POP, 1, case="C1", protocol=PAPER_PROTOCOL)


def test_a_protocol_file_is_read_and_a_bad_one_refused_by_name(tmp_path):
    path = tmp_path / "protocol.toml"
    path.write_text('[protocol]\ntraining = []\npuzzles = ["puzzle-2", "puzzle-3"]\ndrawn = 2\nconditions = ["C1"]\n')
    assert load_protocol(path) == StudyProtocol((), ("puzzle-2", "puzzle-3"), 2, ("C1",))
    for text, message in (('[protocol]\ntraining = []\npuzzles = ["puzzle-2"]\ndrawn = 2\nconditions = ["C1"]\n', "drawn"),
                          ('[protocol]\ntraining = []\npuzzles = ["puzzle-2"]\ndrawn = 1\nconditions = ["C9"]\n', "C9"),
                          ('[protocol]\ntraining = []\npuzzles = ["puzzle-2"]\ndrawn = 1\nconditions = ["C1", "C1"]\n', "distinct"),
                          ('[protocol]\npuzzles = ["puzzle-2"]\ndrawn = 1\nconditions = ["C1"]\n', "missing: training"),
                          ('[protocol]\ntraining = []\npuzzles = "puzzle-2"\ndrawn = 1\nconditions = ["C1"]\n', "list of names"),
                          ("[protocol\n", "not valid TOML")):
        path.write_text(text)
        with pytest.raises(ScenarioError, match=message):
            load_protocol(path)
    path.write_text('[protocol]\ntraining = []\npuzzles = ["puzzle-9"]\ndrawn = 1\nconditions = ["C1"]\n')
    with pytest.raises(HrcoptError, match="puzzle-9"):
        load_protocol(path).plan(load_puzzles(), 0)

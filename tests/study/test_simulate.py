"""Simulated participants play through the session code: finished sessions, the records a
real session leaves, timeouts when a move takes too long, reproducible with a given ``seed``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.humans.population import LognormalDuration, PopulationModel
from hrcopt.study import StudyStore
from hrcopt.study.simulate import simulate_study

POP = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.0]]),
                      {a: LognormalDuration(math.log(6.0), 0.3) for a in "gwb"})


def actions(store: StudyStore) -> list[tuple[int, str, str | None]]:
    return [(t["k"], t["human_action"], t["human_cube"]) for s in store.sessions() for t in store.turns(s["id"])]


def test_participants_play_the_protocol_to_the_end():
    store = StudyStore(":memory:")
    people = simulate_study(store, POP, 3, seed=2)
    assert len(people) == 3 and all(len(p.sessions) == 5 for p in people)
    sessions = store.sessions()
    assert {s["status"] for s in sessions} == {"finished"} and {s["case_name"] for s in sessions} == {"C2"}
    assert [s["kind"] for s in sessions[:5]] == ["training", "training", "study", "study", "study"]
    for t in store.turns():
        assert t["human_duration_s"] == pytest.approx(t["acted_at"] - t["turn_started_at"]) or t["timed_out"]
        assert t["iteration_time_s"] == t["human_time_s"] + t["robot_time_s"]
    assert all(abs(sum(p.probabilities.values()) - 1) < 1e-12 for p in people)


def test_the_same_seed_gives_the_same_study():
    a, b = StudyStore(":memory:"), StudyStore(":memory:")
    pa, pb = simulate_study(a, POP, 4, seed=9), simulate_study(b, POP, 4, seed=9)
    assert actions(a) == actions(b)
    assert [p.probabilities for p in pa] == [p.probabilities for p in pb]
    c = StudyStore(":memory:")
    simulate_study(c, POP, 4, seed=10)
    assert actions(c) != actions(a)


def test_slow_humans_time_out_and_pass():
    slow = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.0]]), {a: LognormalDuration(math.log(30.0), 0.1) for a in "gwb"})
    store = StudyStore(":memory:")
    simulate_study(store, slow, 1, seed=1)  # under C2 the robot places a cube after each pass
    turns = store.turns()
    assert turns and all(t["timed_out"] and t["human_action"] == "w" and t["human_duration_s"] == 20.0 for t in turns)
    assert {s["status"] for s in store.sessions()} == {"finished"}


def test_bad_input_raises_our_errors():
    with pytest.raises(HrcoptError, match="participants"):
        simulate_study(StudyStore(":memory:"), POP, 0)
    other = PopulationModel(("x", "y"), np.array([[1.0, 1.0]]))
    with pytest.raises(HrcoptError, match="g, w, b"):
        simulate_study(StudyStore(":memory:"), other, 1)

"""Simulated participants play through the session code: finished sessions, the records a
real session leaves, timeouts when a move takes too long, reproducible with a given ``seed``;
a population fitted on a scenario task's sessions plays that task."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.humans.population import LognormalDuration, PopulationModel
from hrcopt.scenario import load_scenario
from hrcopt.study import StudyStore
from hrcopt.study.analysis import compare_study
from hrcopt.study.fit import fit_study, turns_from_store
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


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


def handover_population(alpha: list[float], seconds: float) -> PopulationModel:
    load_scenario(HANDOVER)  # registers the task the population was fitted on
    return PopulationModel(("fasten", "wait", "drop"), np.array([alpha]),
                           {a: LognormalDuration(math.log(seconds), 0.2) for a in ("fasten", "wait", "drop")},
                           human="worker", task="handover")


def test_a_tasks_population_plays_its_task_through_the_session_code():
    store = StudyStore(":memory:")
    people = simulate_study(store, handover_population([6.0, 3.0, 1.0], 5.0), 6, seed=3, case="fast")
    sessions = store.sessions()
    assert len(people) == 6 and len(sessions) == 18
    assert {(s["task"], s["case_name"], s["status"]) for s in sessions} == {("handover", "fast", "finished")}
    assert {t["human_action"] for t in store.turns()} == {"fasten", "wait", "drop"}
    assert all(c.replay_agrees for c in compare_study(store))  # every recorded time is the task's


@pytest.mark.slow
def test_the_fit_of_a_simulated_task_study_finds_its_population():
    """40 workers of theta ~ Dirichlet(6, 3, 1) play three handover sessions each under the
    file's "fast" robot; the fit of the database finds the population's mean (0.6, 0.3, 0.1)
    in its intervals."""
    store = StudyStore(":memory:")
    simulate_study(store, handover_population([6.0, 3.0, 1.0], 5.0), 40, seed=3, case="fast")
    fit = fit_study(turns_from_store(store), seed=1, bootstrap=0)
    assert (fit.data.task, fit.data.human, fit.data.actions) == ("handover", "worker", ("fasten", "wait", "drop"))
    for row, truth in zip(fit.population_rows(), (0.6, 0.3, 0.1)):
        assert row["mean_lower"] < truth < row["mean_upper"], row


def test_a_task_left_to_the_clock_records_its_timeout_action():
    """Workers who take 40 s over a 20 s turn: every turn is the file's timeout action, wait, and
    the fast cobot fastens a part on each (0 s + 25 s): three turns, 75 s a session."""
    store = StudyStore(":memory:")
    simulate_study(store, handover_population([1.0, 1.0, 1.0], 40.0), 1, seed=1, case="fast", sessions=2)
    turns = store.turns()
    assert len(turns) == 6 and all(t["timed_out"] and t["human_action"] == "wait" and t["robot_action"] == "help" for t in turns)
    assert [c.measured.total_time_s for c in compare_study(store)] == [75.0, 75.0]

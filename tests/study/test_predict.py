"""Predictions of a fitted population: a population that is one human gives that human's exact
values; nobody beats the optimum that knows the participant; the intervals widen with the
population's uncertainty; bad robots are refused; a scenario task's population predicts the
file's exact times."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrcopt.errors import HrcoptError, UnknownNameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.population import PopulationModel
from hrcopt.scenario import load_scenario
from hrcopt.metrics import get_metric_set
from hrcopt.methods.tabular import tabulate
from hrcopt.sim.exact import evaluate
from hrcopt.study import StudyStore
from hrcopt.study.simulate import simulate_study
from hrcopt.tasks.assembly import AssemblyTask
from hrcopt.tasks.decisions import FrameworkRobot
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS
from hrcopt.study.predict import predict

PUZZLES = ({"id": "three", "cubes": 3},)


def test_a_population_of_one_human_predicts_that_human_on_the_real_puzzle():
    """theta = (0.6, 0.3, 0.1) against C2 on 2 cubes (t_h 20 s, a human pass 0 s; the robot's g
    and c 60 s, its pass 20 s), by hand: C2 waits after a human g, places after a pass, corrects
    an error. On the last slot the human places or passes, theta renormalised (2/3, 1/3):
    V1 = 2/3 * 20 + 1/3 * 60 = 100/3 s; V0 = .6 (40 + V1) + .3 (60 + V1) + .1 (80 + V0), so
    V0 = 800/9 = 88.89 s, and errors 0.1 / 0.9 = 1/9. With errors on the last slot (the paper's
    simulation model) V1 = 380/9 and V0 = 880/9 = 97.78 s, errors 2/9."""
    one = PopulationModel(("g", "w", "b"), np.array([[6e6, 3e6, 1e6]]))
    pr = predict(one, ("C2",), ({"id": "two", "cubes": 2},), draws=3, per_draw=2)
    assert pr.time["two"]["C2"] == pytest.approx(np.full((3, 2), 800 / 9), rel=5e-4)
    assert pr.errors["two"]["C2"] == pytest.approx(np.full((3, 2), 1 / 9), rel=5e-3)
    assert pr.document()["last_slot_errors"] is False


def test_a_population_of_one_human_predicts_that_human():
    one = PopulationModel(("g", "w", "b"), np.array([[6e6, 3e6, 1e6]]))
    pr = predict(one, ("C1", "C2", "C3"), PUZZLES, draws=3, per_draw=2)
    human = HumanModel(0.6, 0.3)
    table = tabulate(AssemblyTask(PAPER_STUDY_DURATIONS, 3, last_slot_errors=False))
    probs = table.chance_probabilities(lambda s, a: human.action_probabilities(s, a))
    for case in ("C1", "C2", "C3"):
        t = pr.time["three"][case]
        assert t.std() < 0.05
        policy = table.policy_from(FrameworkRobot(get_metric_set(case, table.task), humans={"human": human}))
        assert t.mean() == pytest.approx(evaluate(table, probs, policy).mean, rel=5e-4)
    rows = {r["robot"]: r for r in pr.rows()}
    assert rows["C1"]["saved_vs_C1_s"] == 0.0 and "saved_vs_C1_s" in rows["C2"]


@pytest.mark.slow
def test_the_prediction_is_the_mean_of_simulated_sessions():
    """study simulate's participants, the same human, on the 2-cube study puzzle under C2: their
    sessions' accounted time and errors agree with the exact prediction within 3 standard errors
    (and exclude the paper's simulation model's 880/9 s)."""
    one = PopulationModel(("g", "w", "b"), np.array([[6e6, 3e6, 1e6]]))
    store = StudyStore(":memory:")
    simulate_study(store, one, 300, seed=3, protocol=["puzzle-2"] * 5, uncertainty=False)
    turns = [store.turns(s["id"]) for s in store.sessions()]
    times = np.array([sum(t["iteration_time_s"] for t in ts) for ts in turns])
    errors = np.array([sum(t["human_action"] == "b" for t in ts) for ts in turns])
    pr = predict(one, ("C2",), ({"id": "two", "cubes": 2},), draws=2, per_draw=2)
    se = times.std() / np.sqrt(times.size)
    assert abs(times.mean() - pr.time["two"]["C2"].mean()) < 3 * se
    assert abs(times.mean() - 880 / 9) > 6 * se
    assert abs(errors.mean() - pr.errors["two"]["C2"].mean()) < 3 * errors.std() / np.sqrt(errors.size)


def test_the_oracle_bounds_every_robot_participant_by_participant():
    pop = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.5], [2.0, 2.0, 1.0]]))
    pr = predict(pop, ("C1", "C2", "C3", "optimal", "oracle", "adaptive", "bayes"), PUZZLES, draws=8, per_draw=3, horizon=15)
    oracle = pr.time["three"]["oracle"]
    for robot in pr.robots:
        assert np.all(pr.time["three"][robot] >= oracle - 1e-6), robot
    row = next(r for r in pr.rows() if r["robot"] == "C1")
    assert row["time_s_participant_low"] <= row["time_s"] <= row["time_s_participant_high"]
    assert row["time_s_population_low"] <= row["time_s_population_high"]
    assert pr.document()["draws"] == 8


def test_the_learning_robots_play_the_real_puzzle_too():
    """On a one-cube puzzle the only slot is the last: nobody errs there, so every robot's
    expected errors are 0, the learners' too (on the paper's model they were not), and no robot
    is faster than the oracle, participant by participant."""
    pop = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.5]]))
    pr = predict(pop, ("C1", "oracle", "adaptive", "bayes"), ({"id": "one", "cubes": 1},), draws=3, per_draw=4, horizon=6)
    for robot in pr.robots:
        assert np.all(pr.errors["one"][robot] == 0.0), robot
        assert np.all(pr.time["one"][robot] >= pr.time["one"]["oracle"] - 1e-9), robot
    assert "learners_last_slot_errors" not in pr.document()


def test_uncertain_populations_give_wider_intervals():
    sure = PopulationModel(("g", "w", "b"), np.array([[30.0, 10.0, 10.0]]))
    rng = np.random.default_rng(0)
    unsure = PopulationModel(("g", "w", "b"), np.array([[30.0, 10.0, 10.0]]) * rng.uniform(0.05, 0.3, (200, 1)))
    width = {}
    for name, pop in (("sure", sure), ("unsure", unsure)):
        row = next(r for r in predict(pop, ("C1",), PUZZLES, draws=60, per_draw=5).rows())
        width[name] = row["time_s_population_high"] - row["time_s_population_low"]
    assert width["unsure"] > 2 * width["sure"]


def test_bad_requests_raise_our_errors():
    pop = PopulationModel(("g", "w", "b"), np.array([[3.0, 1.0, 1.0]]))
    with pytest.raises(UnknownNameError, match="unknown robot 'C9'"):
        predict(pop, ("C9",), PUZZLES)
    with pytest.raises(HrcoptError, match="draws"):
        predict(pop, ("C1",), PUZZLES, draws=0)
    with pytest.raises(HrcoptError, match="g, w, b"):
        predict(PopulationModel(("x", "y"), np.array([[1.0, 1.0]])), ("C1",), PUZZLES)


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


def test_a_tasks_population_of_one_worker_predicts_the_files_exact_times():
    """A population fitted on handover sessions that is one worker, the file's (0.6, 0.25,
    0.15): the exact expected times of the file's robots, as the scenario's own exact evaluator
    gives them (fast 56.47 s, plain 62.11 s, docs/bring_your_own_task.md), and its errors."""
    load_scenario(HANDOVER)
    one = PopulationModel(("fasten", "wait", "drop"), np.array([[6e10, 2.5e10, 1.5e10]]), human="worker", task="handover")
    pr = predict(one, ("plain", "fast"), draws=3, per_draw=2)
    rows = {r["robot"]: r for r in pr.rows()}
    assert [r["puzzle"] for r in rows.values()] == ["handover", "handover"]
    assert rows["fast"]["time_s"] == pytest.approx(56.47, abs=0.01) and rows["plain"]["time_s"] == pytest.approx(62.11, abs=0.01)
    assert rows["fast"]["human_errors"] == pytest.approx(0.5294, abs=1e-3)


def test_a_population_of_few_sessions_whose_draws_never_complete_says_so():
    """Dirichlet(0.02, 0.02, 1): most workers drawn drop nearly every part (a fasten or a wait of
    probability 1e-20), so the expected time is beyond floating point: one clear error."""
    load_scenario(HANDOVER)
    few = PopulationModel(("fasten", "wait", "drop"), np.array([[0.02, 0.02, 1.0]]), human="worker", task="handover")
    with pytest.raises(HrcoptError, match="robot fast: .*probability too small.*fit more sessions"):
        predict(few, ("fast",), draws=20, per_draw=10)

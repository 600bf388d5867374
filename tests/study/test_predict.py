"""Predictions of a fitted population: a population that is one human gives that human's exact
values; nobody beats the optimum that knows the participant; the intervals widen with the
population's uncertainty; bad robots are refused."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.errors import HrcoptError, UnknownNameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.population import PopulationModel
from hrcopt.tasks.assembly.points import case_policy, exact_time
from hrcopt.study.decisions import PAPER_STUDY_DURATIONS
from hrcopt.study.predict import predict

PUZZLES = ({"id": "three", "cubes": 3},)


def test_a_population_of_one_human_predicts_that_human():
    one = PopulationModel(("g", "w", "b"), np.array([[6e6, 3e6, 1e6]]))
    pr = predict(one, ("C1", "C2", "C3"), PUZZLES, draws=3, per_draw=2)
    for case in ("C1", "C2", "C3"):
        t = pr.time["three"][case]
        assert t.std() < 0.05
        human = HumanModel(0.6, 0.3)
        exact, _ = exact_time(3, PAPER_STUDY_DURATIONS, human, case_policy(case, 3, PAPER_STUDY_DURATIONS, human))
        assert t.mean() == pytest.approx(exact, rel=5e-4)
    rows = {r["robot"]: r for r in pr.rows()}
    assert rows["C1"]["saved_vs_C1_s"] == 0.0 and "saved_vs_C1_s" in rows["C2"]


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

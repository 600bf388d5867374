"""The human-model file: both forms read by one loader, clear errors naming the file and the
key, the fitted JSON read back as written, the population as a behaviour model and a prior."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrcopt.core.agents import Action, Agent
from hrcopt.humans import ActionDistribution
from hrcopt.humans.population import (
    HumanModelFileError,
    LognormalDuration,
    PopulationModel,
    behaviour_probabilities,
    load_human_model,
    population_document,
)

TOML = """
[population]
actions = ["g", "w", "b"]
mean = { g = 0.6, w = 0.2, b = 0.2 }
concentration = 8

[durations]
g = { median_s = 7, sigma = 0.4 }
b = { mu = 2.0, sigma = 0.5 }
"""


def test_a_population_written_by_hand(tmp_path):
    path = tmp_path / "pop.toml"
    path.write_text(TOML)
    model = load_human_model(path)
    assert model.alpha == pytest.approx([4.8, 1.6, 1.6])
    assert model.probabilities == pytest.approx({"g": 0.6, "w": 0.2, "b": 0.2})
    assert isinstance(model.behaviour(), ActionDistribution)
    assert model.behaviour().probabilities == pytest.approx({"g": 0.6, "w": 0.2, "b": 0.2})
    assert model.prior().alpha == pytest.approx((4.8, 1.6, 1.6))
    assert model.duration("g").median_s == pytest.approx(7.0)
    with pytest.raises(HumanModelFileError, match="no duration for action 'w'"):
        model.duration("w")
    agent = Agent("human", "human", (Action("g", 1.0), Action("w", 0.0), Action("b", 1.0)))
    assert model.action_probabilities(None, agent) == pytest.approx({"g": 0.6, "w": 0.2, "b": 0.2})
    theta = model.sample_probabilities(np.random.default_rng(1), 4000)
    assert theta.mean(axis=0) == pytest.approx([0.6, 0.2, 0.2], abs=0.02)


def test_the_json_form_is_read_back_as_written(tmp_path):
    draws = np.array([[4.0, 2.0, 1.0], [5.0, 1.0, 1.0]])
    model = PopulationModel(("x", "y", "z"), draws, {"x": LognormalDuration(1.0, 0.3)}, task="kitting")
    path = tmp_path / "model.json"
    path.write_text(json.dumps(population_document(model)))
    back = load_human_model(path)
    assert back.actions == ("x", "y", "z") and back.task == "kitting"
    assert back.alpha_draws == pytest.approx(draws)
    assert back.durations["x"] == LognormalDuration(1.0, 0.3)
    assert back.mean == pytest.approx(model.mean)
    assert behaviour_probabilities("model.json", ("x", "y", "z"), tmp_path) == pytest.approx(model.probabilities)
    with pytest.raises(HumanModelFileError, match="over the actions x, y, z"):
        behaviour_probabilities(path, ("g", "w", "b"))


@pytest.mark.parametrize("text, message", [
    ("[population]\nmean = {g = 0.5, w = 0.5, b = 0.1}\nconcentration = 2\n", "sum to 1"),
    ("[population]\nalpha = {g = 1, w = 0, b = 1}\n", "population.alpha.w: expected a finite number > 0"),
    ("[population]\nalpha = {g = 1, w = 1}\n", "'b' is missing"),
    ("[population]\nalpha = [1, 1, 1]\nconcentration = 3\n", "not both"),
    ("[population]\nalpha = [1, 1, 1]\n[durations]\ng = {sigma = 1}\n", "durations.g: expected mu or median_s"),
    ("[population]\nalpha = [1, 1, 1]\n[durations]\nq = {mu = 1, sigma = 1}\n", "durations.q: not one of the actions"),
    ("[people]\n", "expected a [population] table"),
    ('{"format": "other"}', "expected a human-model file"),
    ("not toml at all [", "neither JSON nor TOML"),
])
def test_bad_files_name_the_file_and_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(HumanModelFileError) as info:
        load_human_model(path)
    assert message in str(info.value)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_missing_file_says_how_to_make_one(tmp_path):
    with pytest.raises(HumanModelFileError, match="hrcopt study fit"):
        load_human_model(tmp_path / "none.json")

"""The Dirichlet belief about a human (conjugate to the i.i.d. categorical human of Sec. 5.4.1):
posterior mean and update, priors, rounding to a grid of valid models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import InvalidProbabilityError, UnknownActionError
from hrcopt.humans import ActionDistribution
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.bayesian import DirichletHuman, model_of_key, probabilities_of_keys, rounded_key


def test_dirichlet_posterior_mean_and_update():
    belief = DirichletHuman((1, 1, 1))
    assert np.allclose(belief.mean, [1 / 3] * 3)
    belief = belief.observe("ggwb")
    assert belief.counts == (2, 1, 1)
    assert np.allclose(belief.mean, [3 / 7, 2 / 7, 2 / 7])
    model = belief.model()
    assert isinstance(model, ActionDistribution)
    assert model.probabilities == pytest.approx({"g": 3 / 7, "w": 2 / 7, "b": 2 / 7})
    assert HumanModel.of(belief.model(0.01)) == HumanModel(0.43, 0.29)
    assert np.all(belief.std > 0) and np.all(belief.observe("g" * 100).std[1:] < belief.std[1:])


def test_prior_from_a_guess():
    belief = DirichletHuman.from_prior_mean(HumanModel(0.6, 0.3), 10)
    assert belief.alpha == pytest.approx((6, 3, 1))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=3), st.sampled_from([0.01, 0.05, 0.1, 0.5]))
def test_rounded_estimates_are_always_valid_models(raw, resolution):
    p = np.array(raw) + 1e-12
    p = p / p.sum()
    key = rounded_key(p[None, :], resolution)[0]
    model = HumanModel.of(model_of_key(key, resolution))  # raises if I1 + I2 not in (0, 1]
    assert abs(model.i1 - p[0]) <= resolution + 1e-9 and abs(model.i2 - p[1]) <= resolution + 1e-9


def test_the_probabilities_of_many_keys_are_their_models_floats():
    # every key of the 0.01 grid (I1 + I2 <= 1), and keys whose shares would exceed 1 (clipped, as a model's)
    steps = 100
    keys = np.array([(i, j) for i in range(steps + 1) for j in range(steps + 1)])
    rows = probabilities_of_keys(keys, 0.01)
    for key, row in zip(keys, rows):
        probabilities = model_of_key(key, 0.01).probabilities
        assert row.tolist() == [probabilities[a] for a in ("g", "w", "b")]  # the same floats, not approximately
    assert rows[keys.tolist().index([3, 7])].tolist() == [0.03, 0.07, 1.0 - (0.03 + 0.07)]
    assert rows.min() >= 0 and np.all(rows.sum(axis=1) <= 1 + 1e-15)
    with pytest.raises(InvalidProbabilityError, match=r"\[0, 100\].*\[101, 0\]"):
        probabilities_of_keys(np.array([[1, 2], [101, 0]]), 0.01)


def test_a_belief_over_any_actions_is_a_behaviour_model():
    from hrcopt.core import Action, Agent

    belief = DirichletHuman((2, 1, 1), None, ("pick", "idle", "drop")).observe(["pick", "pick"])
    operator = Agent("operator", "human", (Action("pick", 12), Action("idle", 0), Action("drop", 12)))
    assert belief.action_probabilities(None, operator) == pytest.approx({"pick": 4 / 6, "idle": 1 / 6, "drop": 1 / 6})
    model = belief.model(0.01)
    assert isinstance(model, ActionDistribution) and model.probabilities == pytest.approx({"pick": 0.67, "idle": 0.17, "drop": 0.16})


def test_bad_beliefs_raise_our_errors():
    with pytest.raises(InvalidProbabilityError, match="alpha_b"):
        DirichletHuman((1, 1, 0))
    with pytest.raises(InvalidProbabilityError, match="3 concentrations"):
        DirichletHuman((1, 1))
    with pytest.raises(UnknownActionError, match="'x'"):
        DirichletHuman().update("x")
    with pytest.raises(InvalidProbabilityError, match="resolution"):
        rounded_key(np.zeros((1, 3)), 0.3)

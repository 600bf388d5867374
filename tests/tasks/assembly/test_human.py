"""The assembly task's human (Sec. 5.4.1): I1, I2 and I3 as a distribution over g, w, b, and the
grid of 65 humans of Sec. 5.4.3."""

from __future__ import annotations

import pickle

import pytest

from hrcopt.errors import InvalidProbabilityError
from hrcopt.humans import ActionDistribution
from hrcopt.humans.bayesian import model_of_probabilities
from hrcopt.tasks.assembly import HumanModel, paper_grid


def test_a_human_model_is_its_i1_and_i2():
    model = HumanModel(0.6, 0.2)
    assert model == HumanModel(0.6, 0.2) and hash(model) == hash(HumanModel(0.6, 0.2))
    assert model.i3 == pytest.approx(0.2) and model != HumanModel(0.2, 0.6)
    assert repr(model) == "HumanModel(i1=0.6, i2=0.2)" and model.labels() == {"I1": 0.6, "I2": 0.2}
    with pytest.raises(InvalidProbabilityError, match="I1 \\+ I2 must be <= 1"):
        HumanModel(0.7, 0.4)
    with pytest.raises(InvalidProbabilityError, match="I1 \\+ I2 must be > 0"):
        HumanModel(0.0, 0.0)


def test_a_human_model_is_the_distribution_over_g_w_b():
    model = HumanModel(0.5, 0.3)
    assert isinstance(model, ActionDistribution)
    assert model.probabilities == {"g": 0.5, "w": 0.3, "b": 1.0 - (0.5 + 0.3)}
    assert pickle.loads(pickle.dumps(model)) == model  # noqa: S301 - our own bytes


def test_the_i1_i2_view_of_a_distribution_has_the_same_numbers_to_the_last_bit():
    for p in ([0.43, 0.29, 0.28], [0.1, 0.2, 0.7], [0.3, 0.9, 0.0], [3 / 7, 2 / 7, 2 / 7]):
        old = HumanModel(p[0], min(p[1], 1.0 - p[0]))  # how the mean became a model before
        d = model_of_probabilities(p, ("g", "w", "b"))
        assert d.probabilities == old.probabilities and HumanModel.of(d) == old
    with pytest.raises(InvalidProbabilityError, match="'pick'"):
        HumanModel.of(ActionDistribution({"pick": 1.0}))


def test_the_paper_grid_is_65_humans_in_the_authors_order():
    grid = paper_grid()
    assert len(grid) == 65 and grid[0] == HumanModel(0.0, 0.1) and grid[-1] == HumanModel(1.0, 0.0)
    assert all(m.i1 + m.i2 <= 1.0 + 1e-9 for m in grid)

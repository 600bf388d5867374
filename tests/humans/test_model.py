"""Human behaviour models (Sec. 5.4.1) as keys of the robots' caches."""

from __future__ import annotations

import pytest

from hrcopt.errors import InvalidProbabilityError
from hrcopt.humans import ActionDistribution, HumanModel


def test_an_action_distribution_is_one_key_whatever_the_order_of_its_actions():
    a = ActionDistribution({"g": 0.6, "w": 0.2, "b": 0.2})
    b = ActionDistribution({"b": 0.2, "g": 0.6, "w": 0.2})
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert ActionDistribution({"g": 0.5, "w": 0.3, "b": 0.2}) not in {a}
    with pytest.raises(InvalidProbabilityError, match="probabilities must sum to 1, got 0.5"):
        ActionDistribution({"g": 0.5})
    with pytest.raises(InvalidProbabilityError, match="at least one action"):
        ActionDistribution({})


def test_a_human_model_is_its_i1_and_i2():
    model = HumanModel(0.6, 0.2)
    assert model == HumanModel(0.6, 0.2) and hash(model) == hash(HumanModel(0.6, 0.2))
    assert model.i3 == pytest.approx(0.2) and model != HumanModel(0.2, 0.6)
    with pytest.raises(InvalidProbabilityError, match="I1 \\+ I2 must be <= 1"):
        HumanModel(0.7, 0.4)

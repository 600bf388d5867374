"""Human behaviour models (Sec. 5.4.1) as keys of the robots' caches, and the grid of them (Sec. 5.4.3)."""

from __future__ import annotations

import pytest

from hrcopt.errors import InvalidProbabilityError
from hrcopt.humans import ActionDistribution, simplex_points


def test_an_action_distribution_is_one_key_whatever_the_order_of_its_actions():
    a = ActionDistribution({"g": 0.6, "w": 0.2, "b": 0.2})
    b = ActionDistribution({"b": 0.2, "g": 0.6, "w": 0.2})
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert ActionDistribution({"g": 0.5, "w": 0.3, "b": 0.2}) not in {a}
    with pytest.raises(InvalidProbabilityError, match="probabilities must sum to 1, got 0.5"):
        ActionDistribution({"g": 0.5})
    with pytest.raises(InvalidProbabilityError, match="at least one action"):
        ActionDistribution({})


def test_complement_takes_the_last_probability_as_what_the_others_leave():
    d = ActionDistribution.complement([0.6, 0.5, 0.3], ("pick", "idle", "drop"))  # idle clipped to 0.4
    assert d.probabilities == {"pick": 0.6, "idle": 0.4, "drop": 0.0}
    assert ActionDistribution.complement([0.25, 0.75], ("a", "b")).probabilities == {"a": 0.25, "b": 0.75}
    with pytest.raises(InvalidProbabilityError, match="one probability per action"):
        ActionDistribution.complement([0.5], ("a", "b"))


def test_an_action_distribution_pickled_in_another_process_is_the_same_key_here():
    """Action names hash differently in each process (PYTHONHASHSEED): a distribution made and
    pickled in another process must still find the robot cached for an equal one here."""
    import os
    import pickle
    import subprocess
    import sys

    code = ("import pickle, sys; from hrcopt.humans import ActionDistribution; "
            "sys.stdout.buffer.write(pickle.dumps(ActionDistribution({'g': 0.6, 'w': 0.2, 'b': 0.2})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}).stdout
    there = pickle.loads(out)  # noqa: S301 - our own child's bytes
    here = ActionDistribution({"b": 0.2, "g": 0.6, "w": 0.2})
    assert there == here and hash(there) == hash(here) and {here: "robot"}[there] == "robot"


def test_the_simplex_of_g_w_b_in_tenths_is_the_papers_65_models_in_their_order():
    points = simplex_points(("g", "w", "b"), ("b",))
    tenths = [k / 10 for k in range(11)]
    assert [(p["g"], p["w"]) for p in points] == [(a, b) for a in tenths for b in tenths if a + b <= 1 and a + b > 0]
    assert len(points) == 65 and all(abs(sum(p.values()) - 1) < 1e-12 for p in points)


def test_a_coarser_step_and_more_actions_count_the_compositions():
    # 4 actions in steps of 1/4: C(4 + 3, 3) = 35 compositions, the one all on the error left out
    assert len(simplex_points(("a", "b", "c", "d"), ("d",), 0.25)) == 34
    with pytest.raises(InvalidProbabilityError, match="divides 1"):
        simplex_points(("a", "b"), (), 0.3)
    with pytest.raises(InvalidProbabilityError, match="divides 1"):
        simplex_points(("a", "b"), (), 0.0)

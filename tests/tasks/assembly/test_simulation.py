"""The assembly task's two players of the paper's robots' games, numba's compiled kernel and
numpy's vectorised one, play the same games from the same uniforms."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.humans import HumanModel, paper_grid
from hrcopt.tasks.assembly import Durations
from hrcopt.tasks.assembly.simulation import progressive_games


@pytest.mark.parametrize("cubes, ratio", [(2, 1.0), (3, 3.0), (5, 5.0)])
def test_numpy_and_compiled_kernels_play_the_same_games(cubes, ratio):
    durations = Durations.from_ratio(ratio)
    agree = total = 0
    for model in paper_grid():
        for r_g_a, r_g_b in ((1, 0), (0, 0), (0, 1)):
            args = (cubes, durations, model.as_array(), 3000)
            compiled = progressive_games(*args, np.random.default_rng(11), r_g_a, r_g_b, compiled=True)
            vectorised = progressive_games(*args, np.random.default_rng(11), r_g_a, r_g_b, compiled=False)
            for a, b in zip(compiled, vectorised):
                if model.i3 <= 0.6:  # the walk down the intervals: the same multiplications
                    np.testing.assert_array_equal(a, b)
                agree += int(np.sum(a == b))
                total += a.size
    # above I3 = 0.6 both take logarithms, whose last bit may differ between numpy and the
    # compiled code: a draw at an interval's very edge could move (none did here)
    assert agree / total > 0.9999


def test_many_errors_and_no_errors():
    """I3 = 0.9 (the log branch) and I3 = 0 (no b at all) give the same games either way."""
    durations = Durations.from_ratio(2)
    for model in (HumanModel(0.05, 0.05), HumanModel(0.5, 0.5)):
        a = progressive_games(4, durations, model.as_array(), 5000, np.random.default_rng(2), 1, 0, compiled=True)
        b = progressive_games(4, durations, model.as_array(), 5000, np.random.default_rng(2), 1, 0, compiled=False)
        assert np.mean(a[0] == b[0]) > 0.9999 and np.mean(a[2] == b[2]) > 0.9999
        assert a[0].mean() == pytest.approx(b[0].mean(), rel=1e-6)

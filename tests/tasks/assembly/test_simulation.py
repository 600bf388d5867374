"""The assembly task's two players of the paper's robots' games, numba's compiled kernel and
numpy's vectorised one, play the same games from the same uniforms."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.tasks.assembly import Durations
from hrcopt.tasks.assembly.simulation import progressive_games, progressive_summary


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


@pytest.mark.parametrize("cubes, ratio", [(2, 1.0), (4, 5.0)])
def test_compiled_summary_equals_numpy_summary_to_the_last_bit(cubes, ratio):
    """The sweep's points are reduced inside the kernel (no GIL) or by numpy: the same mean,
    std, min, max and error ratio either way, so a sweep's numbers do not depend on which ran."""
    durations = Durations.from_ratio(ratio)
    for model in paper_grid()[::4]:
        if model.i3 > 0.6:
            continue  # logarithms: see above
        for r_g_a, r_g_b in ((1, 0), (0, 0)):
            args = (cubes, durations, model.as_array(), 2000)
            compiled = progressive_summary(*args, np.random.default_rng(5), r_g_a, r_g_b, compiled=True)
            vectorised = progressive_summary(*args, np.random.default_rng(5), r_g_a, r_g_b, compiled=False)
            assert compiled == vectorised
            ta, tb, ratio_a = progressive_games(*args, np.random.default_rng(5), r_g_a, r_g_b, compiled=False)
            assert compiled[0] == pytest.approx((ta.mean(), ta.std(), ta.min(), ta.max()), rel=1e-12)
            assert compiled[1] == pytest.approx((tb.mean(), tb.std(), tb.min(), tb.max()), rel=1e-12)
            assert compiled[2] == pytest.approx(ratio_a.mean(), rel=1e-12)

"""The Bayes-adaptive robot on the paper's grid: the same rows whether the configurations are
solved in this process or in worker processes, and a gain never negative (the Bayes-adaptive
robot is optimal on its population); the grid's populations as Sec. 5.4.3's points."""

from __future__ import annotations

import pytest

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import paper_grid
from hrcopt.tasks.assembly.bayes_grid import gain_grid, grid_population


def test_worker_processes_give_the_same_rows():
    models = paper_grid()[10:13]
    serial = gain_grid((2, 3), (3.0,), (0.0,), horizon=6, models=models)
    parallel = gain_grid((2, 3), (3.0,), (0.0,), horizon=6, models=models, workers=2)
    assert parallel == serial and len(serial) == 6
    assert all(r["gain_s"] >= -1e-9 * r["posterior_mean"] for r in serial)
    with pytest.raises(InvalidGameError, match="workers"):
        gain_grid((2,), (3.0,), (0.0,), horizon=6, models=models, workers=0)


def test_a_grid_point_is_the_belief_after_ten_actions_from_a_uniform_prior():
    assert grid_population(0.1, 0.9, 10.0).alpha == pytest.approx((2.0, 10.0, 1.0))

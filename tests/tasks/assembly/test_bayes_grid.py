"""The Bayes-adaptive robot on the paper's grid: the same rows whether the configurations are
solved in this process or in worker processes, and a gain never negative (the Bayes-adaptive
robot is optimal on its population); the grid's populations as Sec. 5.4.3's points."""

from __future__ import annotations

import pytest

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import paper_grid
from hrcopt.tasks.assembly.bayes_grid import gain_grid, grid_population


@pytest.mark.slow
def test_a_local_dask_cluster_and_an_existing_scheduler_give_the_same_rows():
    from distributed import LocalCluster

    models = paper_grid()[10:13]
    serial = gain_grid((2, 3), (3.0,), (0.0,), horizon=6, models=models)
    local = gain_grid((2, 3), (3.0,), (0.0,), horizon=6, models=models, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster:
        remote = gain_grid((2, 3), (3.0,), (0.0,), horizon=6, models=models, cluster=cluster.scheduler_address)
    assert local == serial and remote == serial and len(serial) == 6
    assert all(r["gain_s"] >= -1e-9 * r["posterior_mean"] for r in serial)


def test_bad_workers_and_an_unreachable_scheduler_raise_our_errors():
    from hrcopt.sim.cluster import ClusterError

    models = paper_grid()[10:11]
    with pytest.raises(InvalidGameError, match="workers"):
        gain_grid((2,), (3.0,), (0.0,), horizon=6, models=models, workers=0)
    with pytest.raises(InvalidGameError, match="not both"):
        gain_grid((2,), (3.0,), (0.0,), horizon=6, models=models, workers=2, cluster="tcp://127.0.0.1:9")
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        gain_grid((2,), (3.0,), (0.0,), horizon=6, models=models, cluster="tcp://127.0.0.1:9", timeout=2)


def test_a_grid_point_is_the_belief_after_ten_actions_from_a_uniform_prior():
    assert grid_population(0.1, 0.9, 10.0).alpha == pytest.approx((2.0, 10.0, 1.0))


def test_the_shared_continuation_gives_each_populations_own_values():
    """The populations of a configuration share the posterior-mean plans and the continuation's
    quadrature at the Dirichlet parameters they meet at (alpha + counts): every row is the value of
    that population's robot solved alone."""
    from hrcopt.core.memo import clear_caches
    from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    models = paper_grid()[20:26]
    rows = gain_grid((3,), (3.0,), (0.0,), horizon=8, models=models)
    task = AssemblyTask(Durations.from_ratio(3.0), 3, last_slot_errors=False)
    for m, row in zip(models, rows):
        clear_caches()
        bayes, pm = BayesAdaptiveRobot(task, grid_population(m.i1, m.i2, 10.0), 8).population_values()
        assert (row["bayes"], row["posterior_mean"], row["bayes_low"], row["bayes_high"]) == (bayes.value, pm.value, bayes.low, bayes.high)

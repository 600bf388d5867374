"""Sweeps: same seed, same numbers whatever runs them (in-process, threads, a real local Dask
cluster, an existing scheduler); bad addresses; no half-written tables after an interrupt."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from hrcopt.errors import HrcoptError
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.files import atomic_write
from hrcopt.tasks.assembly.tables import write_tables
from hrcopt.tasks.assembly.sweep import ClusterError, Configuration, paper_configurations, run_sweep
from hrcopt.tasks.assembly.simulation import COMPILED_ABOVE

CONFIGS = paper_configurations(ratios=(1.5, 4.0), cubes=(2, 5))
MODELS = paper_grid()[::9]


@pytest.fixture(scope="module")
def reference():
    return run_sweep(CONFIGS, MODELS, games=400, seed=9, threads=1, progress=False)


def test_paper_grid_shape():
    configs = paper_configurations()
    assert len(configs) == 24 and len(paper_grid()) == 65
    assert {c.ratio for c in configs} == {1.0, 1.5, 2.0, 3.0, 4.0, 5.0} and {c.cubes for c in configs} == {2, 3, 4, 5}


def test_threads_do_not_change_numbers(reference):
    again = run_sweep(CONFIGS, MODELS, games=400, seed=9, threads=2, progress=False)
    assert again.results == reference.results
    other = run_sweep(CONFIGS, MODELS, games=400, seed=10, threads=1, progress=False)
    assert other.results != reference.results


def test_one_pool_of_threads_over_the_compiled_sweep_gives_the_same_numbers():
    """Above COMPILED_ABOVE games the points run on one pool of threads across the
    configurations; the configurations reach ``on_result`` in order, with the numbers of one
    thread."""
    configs = paper_configurations(ratios=(2.0,), cubes=(2, 3))
    seen = []
    threaded = run_sweep(configs, games=8_000, seed=4, threads=2, progress=False, on_result=lambda c, _: seen.append(c))
    assert len(configs) * 65 * 8_000 > COMPILED_ABOVE and seen == configs
    assert threaded.results == run_sweep(configs, games=8_000, seed=4, threads=1, progress=False).results


def test_point_numbers_do_not_depend_on_the_grid(reference):
    # a point's seed depends on (seed, cubes, durations, index), not on the other configurations
    alone = run_sweep(CONFIGS[1:2], MODELS, games=400, seed=9, progress=False)
    assert alone[CONFIGS[1]] == reference[CONFIGS[1]]


def test_local_dask_cluster_and_existing_scheduler(reference):
    from distributed import LocalCluster

    on_dask = run_sweep(CONFIGS, MODELS, games=400, seed=9, workers=2, progress=False)
    assert on_dask.results == reference.results
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(CONFIGS, MODELS, games=400, seed=9, cluster=cluster.scheduler_address, progress=False)
    assert remote.results == reference.results


def test_unreachable_scheduler_is_one_clear_error():
    start = time.monotonic()
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        run_sweep(CONFIGS[:1], MODELS, games=10, cluster="tcp://127.0.0.1:9", timeout=2, progress=False)
    assert time.monotonic() - start < 30


@pytest.mark.slow  # the client tries the closed port for reproduce's 10 s connect timeout
def test_cli_unreachable_scheduler_exits_2(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "reproduce", "--out", str(out),
                           "--games", "10", "--cluster", "tcp://127.0.0.1:9"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("hrcopt: error: cannot reach the Dask scheduler"), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()  # nothing written: no half-made results directory


def test_exact_sweep_matches_pointwise():
    from hrcopt.tasks.assembly import exact_point

    ex = run_sweep(CONFIGS, MODELS, exact=True, progress=False)
    for c in CONFIGS:
        for p, m in zip(ex[c], MODELS):
            assert p == exact_point(c.cubes, c.durations, m)
            assert p.games is None and p.c3_min is None


@pytest.mark.parametrize("kwargs,match", [
    ({"configurations": []}, "empty"),
    ({"models": []}, "empty"),
    ({"games": 0}, "games"),
    ({"workers": 0}, "workers"),
    ({"workers": 2, "cluster": "tcp://x:1"}, "either"),
])
def test_bad_sweep_input(kwargs, match):
    args = {"configurations": CONFIGS[:1], "models": MODELS, "games": 10, "progress": False}
    args.update(kwargs)
    with pytest.raises(HrcoptError, match=match):
        run_sweep(**args)


def test_interrupted_sweep_leaves_no_half_written_table(tmp_path):
    written = []

    def on_result(config, rows):
        if written:
            raise KeyboardInterrupt  # Ctrl-C while the second configuration's table is due
        written.append(write_tables(rows, tmp_path, config.slug))

    with pytest.raises(KeyboardInterrupt):
        run_sweep(CONFIGS, MODELS, games=50, seed=1, progress=False, on_result=on_result)
    names = sorted(p.name for p in tmp_path.iterdir())
    stem = CONFIGS[0].slug
    assert names == [f"{stem}.csv", f"{stem}.parquet", f"{stem}.txt"]


def test_atomic_write_interrupted_mid_file(tmp_path):
    target = tmp_path / "table.txt"

    def half(path):
        path.write_text("half a tab")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half)
    assert list(tmp_path.iterdir()) == []


def test_no_progress_bar_when_piped():
    proc = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "simulate", "--cubes", "2", "--ratio", "2",
                           "--games", "50", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stderr == ""


def test_user_grid_with_durations():
    from hrcopt.tasks.assembly import Durations

    config = Configuration(3, Durations((10, 0, 12), (40, 5, 40)))
    res = run_sweep([config], [HumanModel(0.5, 0.2)], games=100, progress=False)
    assert config.slug == "cubes3_th10-0-12_tr40-5-40" and len(res[config]) == 1

"""The grid study of any scenario file's task (Sec. 5.4.3): the grid of human models, the
puzzle's study equal to the paper reproduction's tables, the Monte Carlo's intervals around the
exact values, the seeding by point, and the [grid] table's checks."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from hrcopt.errors import ScenarioError
from hrcopt.scenario import load_scenario, parse_scenario
from hrcopt.scenario.grid import (
    OPTIMAL,
    GridConfiguration,
    configuration_rows,
    grid_points,
    grid_robots,
    run_grid,
)
from hrcopt.scenario.model import GridSpec
from hrcopt.tasks.assembly.sweep import Configuration, run_sweep
from hrcopt.tasks.assembly.tables import results_frame
from tests.scenario.helpers import paper_durations

HANDOVER = "docs/examples/handover.toml"


@pytest.fixture(scope="module")
def handover():
    from pathlib import Path

    return load_scenario(str(Path(__file__).resolve().parents[2] / HANDOVER))


def test_the_handover_grid_sweeps_the_worker_leaving_out_only_drop(handover):
    with pytest.raises(ScenarioError, match="grid.step: expected a step that divides 1"):
        grid_points(handover, GridSpec(step=0.0))
    points = grid_points(handover, GridSpec())
    assert len(points) == 65 and {"fasten": 0.0, "wait": 0.0, "drop": 1.0} not in points
    assert grid_robots(handover, GridSpec(metrics=("fast", "plain"))) == (["fast", OPTIMAL, "plain"], "plain")


def test_the_puzzle_study_equals_the_reproductions_tables():
    """The shipped C3 file with t_h = {15, 0, 15} and the robot's durations scaled by the paper's
    ratios: the exact columns equal those hrcopt reproduce writes (tables/exact/*.csv) to the
    error ratio's truncation, the Monte Carlo's within sampling error of its table."""
    scenario = load_scenario("assembly_c3")
    spec = GridSpec(units=(3,), durations=paper_durations(1.0), scales=(3.0,), metrics=("C3", "C1"), optimal=False)
    frame = run_grid(scenario, spec, games=500, seed=1).frame
    c3 = frame[frame["robot"] == "C3"].reset_index(drop=True)
    c1 = frame[frame["robot"] == "C1"].reset_index(drop=True)
    config = Configuration.from_ratio(3, 3.0)
    exact = results_frame(run_sweep([config], exact=True, progress=False)[config])
    mc = results_frame(run_sweep([config], games=500, seed=1, progress=False)[config])
    assert np.allclose(c3["P(g)"], exact["I1"]) and np.allclose(c3["P(w)"], exact["I2"])
    for ours, theirs in (("exact_mean", "c3_mean"), ("exact_std", "c3_std"), ("exact_error_ratio", "error_ratio"),
                         ("exact_time_improvement", "time_improvement"), ("exact_human_error_reduction", "human_error_reduction")):
        assert np.abs(c3[ours] - exact[theirs]).max() < 1e-8, ours
    assert np.abs(c1["exact_mean"] - exact["c1_mean"]).max() < 1e-8
    assert exact["time_improvement"].max() == pytest.approx(40.0, abs=0.05)  # Figure S2's maximum
    se = np.sqrt(2) * c3["mc_time_improvement_se"]  # two independent estimates of one value
    assert (np.abs(c3["mc_time_improvement"] - mc["time_improvement"]) <= 5 * se + 1e-9).all()


def test_the_monte_carlos_intervals_cover_the_exact_values(handover):
    spec = GridSpec(step=0.25, metrics=("fast", "plain"))
    frame = run_grid(handover, spec, games=2000, seed=3).frame
    for figure in ("mean", "time_improvement"):
        rows = frame.dropna(subset=[f"mc_{figure}"])
        rows = rows[rows[f"mc_{figure}_se"] > 0]
        covered = (rows[f"mc_{figure}_ci_low"] <= rows[f"exact_{figure}"]) & (rows[f"exact_{figure}"] <= rows[f"mc_{figure}_ci_high"])
        assert len(rows) >= 15 and covered.mean() >= 0.8, (figure, covered.mean())


def test_every_point_is_seeded_by_itself_not_by_the_run(handover):
    spec = GridSpec(step=0.5, units=(2, 3), metrics=("fast", "plain"), optimal=False)
    whole = run_grid(handover, spec, games=200, seed=5).frame
    alone = configuration_rows(handover, spec, GridConfiguration(3, 1.0), 200, 5)
    part = whole[whole["units"] == 3].reset_index(drop=True)
    assert [r["mc_mean"] for r in alone] == part["mc_mean"].tolist()


def test_the_scales_multiply_the_robots_durations(handover):
    """Scale 2: the exact time of the file with every cobot duration doubled by hand."""
    spec = GridSpec(points=({"fasten": 1.0, "wait": 0.0, "drop": 0.0},), scales=(1.0, 2.0), metrics=("plain",))
    frame = run_grid(handover, spec, games=None).frame
    plain = frame[frame["robot"] == "plain"]
    first, second = plain["exact_mean"].tolist()
    scaled = handover.with_parameters(durations={"cobot": {"help": 50, "hand_tool": 12, "fix": 30}})
    assert second == pytest.approx(scaled.evaluate(["plain"], {"worker": _always_fasten()})["plain"].mean)
    assert second > first


def _always_fasten():
    from hrcopt.humans import ActionDistribution

    return ActionDistribution({"fasten": 1.0, "wait": 0.0, "drop": 0.0})


def test_the_grid_table_of_a_file_is_read(handover):
    doc = copy.deepcopy(dict(handover.document))
    doc["grid"] = {"step": 0.5, "units": [2], "scales": [1, 2], "metrics": ["fast", "plain"], "optimal": False}
    s = parse_scenario(doc, "grid.toml")
    assert s.grid == GridSpec("worker", 0.5, None, (2,), None, (1.0, 2.0), ("fast", "plain"), False)
    study = run_grid(s, games=None)
    assert len(study.frame) == 5 * 2 * 2 and study.robots == ("fast", "plain")


@pytest.mark.parametrize("grid, needle", [
    ({"stride": 1}, "grid.stride: expected one of the keys"),
    ({"step": 0.3}, "grid.step: expected a step that divides 1"),
    ({"human": "cobot"}, "grid.human: expected one of worker"),
    ({"points": [{"fasten": 0.5, "wait": 0.2}]}, "grid.points[0]: expected probabilities of 'worker'"),
    ({"points": [{"weld": 1.0}]}, "grid.points[0].weld: expected one of fasten, wait, drop"),
    ({"scales": [0]}, "grid.scales[0]: expected a number > 0"),
    ({"metrics": ["fast", "fast"]}, "grid.metrics: expected metric sets of the file, each once"),
    ({"durations": {"cobot": {"fly": 3}}}, "grid.durations.cobot.fly: expected one of help"),
])
def test_a_bad_grid_table_names_the_key(handover, grid, needle):
    doc = copy.deepcopy(dict(handover.document))
    doc["grid"] = grid
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, "grid.toml")
    assert needle in str(info.value) and str(info.value).startswith("grid.toml: ")


@pytest.mark.slow
def test_on_dask_the_same_numbers(handover):
    spec = GridSpec(step=0.5, units=(2, 3), metrics=("fast", "plain"))
    here = run_grid(handover, spec, games=300, seed=2).frame
    there = run_grid(handover, spec, games=300, seed=2, workers=2).frame
    assert here.equals(there)


def test_a_robot_that_cannot_complete_the_task_at_a_point_is_named_with_the_point(handover):
    """A cobot that never helps (R = -1 for help) against a worker who never fastens: the task
    never ends; the error names the configuration and the point, nothing is written."""
    doc = copy.deepcopy(dict(handover.document))
    doc["metric_sets"]["idle"] = {"description": "never helps", "terms": [{"metrics": ["time_to_completion"], "rule": {
        "default": 1, "cases": [{"value": -1, "when": [{"left": "a(self)", "op": "==", "right": "help"}]}]}}]}
    s = parse_scenario(doc, "idle.toml")
    with pytest.raises(ScenarioError) as info:
        run_grid(s, GridSpec(step=0.5, metrics=("idle", "plain")), games=None)
    message = str(info.value)
    assert "never completes the task" in message and "P(fasten) = 0, P(wait) = 0.5, P(drop) = 0.5" in message


def test_a_scheduler_that_cannot_be_reached_is_named(handover):
    from hrcopt.sim.cluster import ClusterError

    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"):
        run_grid(handover, GridSpec(step=0.5), games=None, cluster="tcp://127.0.0.1:9", timeout=1.0)
    with pytest.raises(ScenarioError, match="either workers"):
        run_grid(handover, GridSpec(step=0.5), games=None, workers=2, cluster="tcp://127.0.0.1:9")

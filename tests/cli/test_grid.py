"""``hrcopt study-grid`` and ``hrcopt plot`` in process (typer's CliRunner): the handover
example's grid study, whose exact column is ``hrcopt simulate --exact`` at the grid's points,
its figures, a table drawn again, and bad input in one line with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from hrcopt.cli.app import run_app
from hrcopt.cli.main import app

HANDOVER = str(Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml")


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid") / "handover"
    result = CliRunner().invoke(app, ["study-grid", HANDOVER, "--step", "0.25", "--metrics", "fast,shared,plain",
                                      "--games", "300", "--no-figures", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "optimal against plain: max time improvement" in result.output
    return out


@pytest.mark.parametrize("point", [{"fasten": 0.5, "wait": 0.25, "drop": 0.25}, {"fasten": 0.25, "wait": 0.75, "drop": 0.0},
                                   {"fasten": 1.0, "wait": 0.0, "drop": 0.0}])
def test_the_exact_column_is_simulate_exact_at_the_grids_points(grid, point):
    frame = pd.read_csv(grid / "grid.csv")
    rows = frame[(frame["P(fasten)"] == point["fasten"]) & (frame["P(wait)"] == point["wait"])].set_index("robot")
    behaviour = ",".join(f"worker.{a}={p}" for a, p in point.items())
    result = CliRunner().invoke(app, ["simulate", HANDOVER, "--exact", "--metrics", "fast,shared,plain", "--behaviour",
                                      behaviour, "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    for robot in ("fast", "shared", "plain"):
        assert rows.loc[robot, "exact_mean"] == pytest.approx(doc["results"][robot]["mean"], rel=1e-12)
        assert rows.loc[robot, "exact_std"] == pytest.approx(doc["results"][robot]["std"], rel=1e-12)
        assert rows.loc[robot, "exact_human_errors"] == pytest.approx(doc["results"][robot]["human_errors"], rel=1e-12)
    by_robot = {c["robot"]: c for c in doc["comparisons"]}
    for robot in ("fast", "shared"):
        assert rows.loc[robot, "exact_time_improvement"] == pytest.approx(by_robot[robot]["time_improvement"], abs=1e-9)
        assert rows.loc[robot, "exact_human_error_reduction"] == pytest.approx(by_robot[robot]["human_error_reduction"],
                                                                                 abs=1e-9)


@pytest.mark.slow
def test_the_figures_and_index_are_written(tmp_path):
    out = tmp_path / "handover"
    result = CliRunner().invoke(app, ["study-grid", HANDOVER, "--step", "0.25", "--metrics", "fast,plain", "--games", "200",
                                      "--formats", "png", "--out", str(out)])
    assert result.exit_code == 0, result.output
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == sorted(f"units3_scale1_{r}_{q}.png" for r in ("fast", "optimal")
                             for q in ("time_improvement", "human_error_reduction"))
    assert "figures/units3_scale1_optimal_time_improvement.png" in (out / "index.md").read_text()


def test_plot_draws_the_table_again(grid, tmp_path):
    out = tmp_path / "again.svg"
    result = CliRunner().invoke(app, ["plot", str(grid / "grid.parquet"), "--x", "P(wait)", "--y", "mc_time_improvement",
                                      "--colour", "P(fasten)", "--robot", "optimal", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert 'id="maximum"' in out.read_text()


@pytest.mark.parametrize("args, needle", [
    (["study-grid", HANDOVER, "--step", "0.3", "--exact"], "divides 1"),
    (["study-grid", HANDOVER, "--metrics", "fast,nobody", "--exact"], "nobody"),
    (["study-grid", HANDOVER, "--points", "fasten=0.5", "--exact"], "--points: expected probabilities in [0, 1] that sum to 1"),
    (["study-grid", HANDOVER, "--scales", "0", "--exact"], "--scales: expected numbers > 0"),
    (["plot", HANDOVER, "--x", "P(wait)"], "expected a table of a grid study"),
])
def test_bad_input_is_one_line_with_exit_status_2(args, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_app(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err

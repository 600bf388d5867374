"""The grid study's report: the tables read back as the data they were written from, the
paper's figure types with the maximum marked at the table's maximum and the exact value there,
and ``plot_table``'s axes."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from hrcopt.errors import ScenarioError
from hrcopt.report.grid import grid_figure, plot_table, read_table, write_grid_report
from hrcopt.scenario import load_scenario
from hrcopt.scenario.grid import run_grid
from hrcopt.scenario.model import GridSpec
from hrcopt.tasks.assembly.figures import EXACT, MAXIMUM, MAXIMUM_BOX

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def study():
    s = load_scenario(str(ROOT / "docs/examples/handover.toml"))
    return run_grid(s, GridSpec(step=0.2, metrics=("fast", "plain")), games=400, seed=4)


def _marked(fig, gid: str):
    return [a for ax in fig.axes for a in (*ax.lines, *ax.texts) if a.get_gid() == gid]


def test_the_tables_read_back_as_the_study(study, tmp_path):
    write_grid_report(study, tmp_path / "out", figures=False)
    csv, parquet = read_table(tmp_path / "out" / "grid.csv"), read_table(tmp_path / "out" / "grid.parquet")
    pd.testing.assert_frame_equal(parquet, study.frame)
    pd.testing.assert_frame_equal(csv, study.frame, check_dtype=False)
    assert json.loads((tmp_path / "out" / "grid.json").read_text())["robots"] == ["fast", "optimal", "plain"]


@pytest.mark.slow
def test_the_figures_are_written_with_the_maximum_and_the_exact_value_marked(study, tmp_path):
    written = write_grid_report(study, tmp_path / "out", formats=("svg",))
    # two robots against the baseline x (Eq. 16, Eq. 17)
    assert len(written["figures"]) == 4 and all(p.stat().st_size > 0 for p in written["figures"])
    svg = (tmp_path / "out" / "figures" / "units3_scale1_optimal_time_improvement.svg").read_text()
    assert f'id="{MAXIMUM}"' in svg and f'id="{EXACT}"' in svg
    # the figure's text (an SVG comment per text) against the table written beside it
    table = read_table(tmp_path / "out" / "grid.csv")
    rows = table[table["robot"] == "optimal"]
    best = rows.loc[rows["mc_time_improvement"].idxmax()]
    assert f"<!-- maximum {best['mc_time_improvement']:.1f} % (400 games) -->" in svg
    assert f"<!-- exact there: {best['exact_time_improvement']:.1f} % (\u25c7) -->" in svg
    assert "units3_scale1_fast_human_error_reduction" in (tmp_path / "out" / "index.md").read_text()


@pytest.mark.parametrize("quantity", ["time_improvement", "human_error_reduction"])
def test_the_figure_marks_the_tables_maximum_and_the_exact_value_there(study, quantity):
    config = study.configurations[0]
    fig = grid_figure(study, config, "optimal", quantity)
    rows = study.frame[study.frame["robot"] == "optimal"]
    best = rows.loc[rows[f"mc_{quantity}"].idxmax()]
    [star] = _marked(fig, MAXIMUM)
    assert star.get_xdata()[0] == best["P(wait)"] and star.get_ydata()[0] == pytest.approx(best[f"mc_{quantity}"])
    [diamond] = _marked(fig, EXACT)
    assert diamond.get_ydata()[0] == pytest.approx(best[f"exact_{quantity}"])
    [box] = _marked(fig, MAXIMUM_BOX)
    assert f"maximum {best[f'mc_{quantity}']:.1f} %" in box.get_text()
    assert f"exact there: {best[f'exact_{quantity}']:.1f} %" in box.get_text()
    ax = fig.axes[0]
    assert ax.get_xlabel() == "Values of P(wait)" and "P(fasten) = 0.2" in [t.get_text() for t in ax.texts]


def test_plot_draws_other_axes_with_a_panel_per_facet_and_the_maximum(study):
    from hrcopt.tasks.assembly.figures import box_extent

    fig = plot_table(study.frame, "P(fasten)", "mc_mean", colour="P(wait)")
    rows = study.frame[study.frame["robot"] == "fast"]  # the first robot that is not the baseline
    [star] = _marked(fig, MAXIMUM)
    assert star.get_ydata()[0] == pytest.approx(rows["mc_mean"].max())
    assert fig.axes[0].get_xlabel() == "P(fasten)" and "95 % interval" in fig.axes[0].get_ylabel()
    [box] = _marked(fig, MAXIMUM_BOX)
    x, y = fig.axes[0].transData.transform((star.get_xdata()[0], star.get_ydata()[0]))
    assert not box_extent(box, fig.canvas.get_renderer()).contains(x, y)  # the box leaves the star seen
    panels = plot_table(study.frame, "P(wait)", "exact_mean", colour="P(fasten)", facet="robot")
    assert [a.get_title() for a in panels.axes if a.get_xlabel() == "P(wait)"] == [f"robot = {r}" for r in study.robots]
    assert len(_marked(panels, MAXIMUM)) == 3
    both = plot_table(study.frame.assign(panel=study.frame["point"] % 2), "P(wait)", "exact_mean", facet="panel",
                      where={"P(fasten)": 0.2})
    assert len([a for a in both.axes if a.get_xlabel() == "P(wait)"]) == 2


@pytest.mark.parametrize("kwargs, needle", [
    ({"x": "P(run)"}, "--x: expected a column of the table"),
    ({"x": "P(wait)", "robot": "nobody"}, "--robot: expected a robot of the table (fast, optimal, plain)"),
    ({"x": "P(wait)", "where": {"units": 9}}, "the rows chosen have no value"),
])
def test_plot_refuses_what_the_table_does_not_have(study, kwargs, needle):
    with pytest.raises(ScenarioError) as info:
        plot_table(study.frame, y="exact_mean", **kwargs)
    assert needle in str(info.value)


def test_read_table_wants_a_grid_table(tmp_path):
    with pytest.raises(ScenarioError, match="expected a table of a grid study"):
        read_table(tmp_path / "grid.txt")


def test_plot_draws_reproduces_tables_too():
    """A table of hrcopt reproduce (no robot column): Figure 7's configuration, exactly, whose
    maximum is the paper's 66.7 % (Sec. 5.4.4.1)."""
    from hrcopt.tasks.assembly.sweep import Configuration, run_sweep
    from hrcopt.tasks.assembly.tables import results_frame

    config = Configuration.from_ratio(4, 5.0)
    fig = plot_table(results_frame(run_sweep([config], exact=True, progress=False)[config]), "I2", "time_improvement",
                     colour="I1")
    [star] = _marked(fig, MAXIMUM)
    assert star.get_ydata()[0] == pytest.approx(66.7, abs=0.05)

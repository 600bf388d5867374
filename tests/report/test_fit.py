"""The fit's figures read as data (hrcopt study fit's probabilities.png): the legend hides no
participant's interval, and the population's band is labelled as the interval it is."""

from __future__ import annotations

from hrcopt.report.fit import probabilities_figure
from hrcopt.study.fit import fit_study, turns_from_csv

from tests.study.helpers import pick_idle_drop_csv


def test_the_probabilities_legend_hides_no_interval_and_names_the_band_an_interval(tmp_path):
    path = tmp_path / "turns.csv"
    pick_idle_drop_csv(path, 8)
    fit = fit_study(turns_from_csv(path, ("pick", "idle", "drop")), seed=2, bootstrap=0, permutations=20, replications=20)
    fig = probabilities_figure(fit)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["population mean, 90 % interval", "population mean",
                                                          "participant, mean and interval"]
    box = legend.get_window_extent(renderer)
    for ax in fig.axes:
        assert ax.get_legend() is None
        assert not box.overlaps(ax.get_window_extent(renderer))  # below the panels, over no interval
    assert fig.bbox.contains(box.x0, box.y0) and fig.bbox.contains(box.x1, box.y1)

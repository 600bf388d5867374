"""``hrcopt compare`` on the puzzle: every Monte Carlo figure of the adaptive robot (adaptive.csv,
headline.json, the text) carries its standard error and 95 % interval, the same numbers numpy
gives from the games themselves (the mean's s / sqrt(n), ddof = 1; the mean over independent
points' sqrt(sum se^2) / n; mean +/- 1.96 se)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hrcopt.cli.main import run_app
from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.sim.adaptive import simulate_adaptive
from hrcopt.tasks.assembly import Durations, paper_grid
from hrcopt.tasks.assembly.compare import _assembly_adaptive

Z = 1.959963984540054
GAMES = 30


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "c"
    code = run_app(["compare", "--cubes", "2", "--ratios", "3", "--pass-times", "0", "--games", str(GAMES), "--no-figures",
                    "--out", str(out)])
    assert code == 0
    return out


@pytest.mark.slow
def test_the_adaptive_tables_figures_have_numpys_standard_error_and_interval(compared, capsys):
    frame = pd.read_csv(compared / "adaptive.csv")
    assert len(frame) == 65
    # the point of the largest spread, played again with compare's seed for it: (seed, cubes, ratio x 1000,
    # pass x 1000, index)
    k = int(frame["regret_se"].idxmax())
    model = paper_grid()[k]
    robot = _assembly_adaptive(2, Durations.from_ratio(3.0).with_passes(human=0.0), "optimal", DirichletHuman((1, 1, 1)),
                               0.01, "immediate")
    games = simulate_adaptive(robot, model, GAMES, np.random.SeedSequence([1, 2, 3000, 0, k]))
    diff = games.adaptive.time - games.known.time
    row = frame.iloc[k]
    assert (row["I1"], row["I2"]) == pytest.approx((model.i1, model.i2))
    se = np.std(diff, ddof=1) / np.sqrt(GAMES)
    assert se > 0
    assert row["regret"] == pytest.approx(diff.mean())
    assert row["regret_se"] == pytest.approx(se)
    assert (row["regret_ci_low"], row["regret_ci_high"]) == pytest.approx((diff.mean() - Z * se, diff.mean() + Z * se))
    assert row["relative_regret_pct_se"] == pytest.approx(100 * se / row["known_exact"])
    errors = games.adaptive.errors
    assert row["adaptive_errors_se"] == pytest.approx(np.std(errors, ddof=1) / np.sqrt(GAMES))
    assert row["adaptive_mean_ci_high"] == pytest.approx(games.adaptive.time.mean()
                                                         + Z * np.std(games.adaptive.time, ddof=1) / np.sqrt(GAMES))
    # the headline: the mean of 65 independent points and its standard error sqrt(sum se^2) / 65
    [headline] = json.loads((compared / "headline.json").read_text())["adaptive"]
    mean_se = np.sqrt(np.sum(frame["regret_se"] ** 2)) / 65
    assert headline["mean_regret_s"] == pytest.approx(frame["regret"].mean())
    assert headline["standard_error"]["mean_regret_s"] == pytest.approx(mean_se)
    assert headline["interval_95"]["mean_regret_s"] == pytest.approx([frame["regret"].mean() - Z * mean_se,
                                                                      frame["regret"].mean() + Z * mean_se])
    worst = frame["relative_regret_pct"].idxmax()
    assert headline["largest_relative_regret_pct"] == pytest.approx(frame["relative_regret_pct"].max())
    assert headline["standard_error"]["largest_relative_regret_pct"] == pytest.approx(frame["relative_regret_pct_se"][worst])
    # the text prints the same figures
    run_app(["compare", "--cubes", "2", "--ratios", "3", "--pass-times", "0", "--games", str(GAMES), "--no-figures",
             "--out", str(compared.parent / "text")])
    text = capsys.readouterr().out
    low, high = headline["interval_95"]["mean_regret_s"]
    assert (f"mean regret {headline['mean_regret_s']:.2f} s (se {mean_se:.2f}, 95 % [{low:.2f}, {high:.2f}])") in text

"""``hrcopt simulate`` on the paper's puzzle: its JSON document, and bad input in one line with
exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hrcopt.tasks.assembly import paper_grid


def test_cli_simulate_json_shape():
    proc = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "simulate", "--cubes", "4", "--ratio", "5",
                           "--exact", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert {"cubes", "ratio", "games", "exact", "rows"} <= set(doc)
    assert doc["exact"] is True and len(doc["rows"]) == len(paper_grid())
    row = doc["rows"][-1]
    assert list(row) == ["I1", "I2", "c3_mean", "c1_mean", "c3_std", "c1_std", "c3_min", "c3_max", "c1_min",
                         "c1_max", "time_improvement", "human_error_reduction"]
    assert row["c3_min"] is None and row["time_improvement"] == pytest.approx(66.6667, abs=1e-4)


@pytest.mark.parametrize("args,needle", [
    (["--cubes", "0"], "cubes must be an integer >= 1"),
    (["--ratio", "0"], "ratio"),
    (["--games", "0"], "games must be an integer >= 1"),
    (["--i1", "0.8", "--i2", "0.4"], "I1 + I2 must be <= 1"),
    (["--human-time", "-5,0,15"], "human time"),
    (["--robot-time", "15,-1,15"], "robot time"),
])
def test_cli_bad_input_one_line_exit_2(args, needle):
    proc = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "simulate", *args], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr, proc.stderr


def test_cli_simulate_gives_each_monte_carlo_figure_numpys_standard_error_and_interval(capsys):
    from hrcopt.cli.main import run_app
    from hrcopt.tasks.assembly import Durations, HumanModel
    from hrcopt.tasks.assembly.points import case_policy, point_seed, simulate_point
    from hrcopt.tasks.assembly.simulation import progressive_games

    import numpy as np

    z, n, model, durations = 1.959963984540054, 3000, HumanModel(0.5, 0.3), Durations.from_ratio(3.0)
    assert run_app(["simulate", "--cubes", "3", "--ratio", "3", "--games", str(n), "--i1", "0.5", "--i2", "0.3", "--json"]) == 0
    [row] = json.loads(capsys.readouterr().out)["rows"]
    # the same paired games, played again from the point's seed: C3 (answers g with w) against C1 (g with g)
    assert case_policy("C3", 3, durations, model).progressive_reactions[0] == 1
    c3, c1, ratios = progressive_games(3, durations, model.as_array(), n, np.random.Generator(np.random.PCG64(
        point_seed(1, 3, durations, 0))), 1, 0)
    se = row["standard_error"]
    assert row["c3_mean"] == pytest.approx(c3.mean()) and se["c3_mean"] == pytest.approx(c3.std(ddof=1) / np.sqrt(n))
    assert se["c1_mean"] == pytest.approx(c1.std(ddof=1) / np.sqrt(n))
    # Eq. 16, 100 (1 - a / b), by the delta method: Var(a / b) = (Var x - 2 r Cov + r^2 Var y) / (n b^2)
    a, b = c3.mean(), c1.mean()
    cov = np.cov(c3, c1)
    r = a / b
    ti_se = 100 * np.sqrt((cov[0, 0] - 2 * r * cov[0, 1] + r * r * cov[1, 1]) / (n * b * b))
    assert row["time_improvement"] == pytest.approx(100 * (1 - r)) and se["time_improvement"] == pytest.approx(ti_se)
    assert row["interval_95"]["time_improvement"] == pytest.approx([100 * (1 - r) - z * ti_se, 100 * (1 - r) + z * ti_se])
    # Eq. 17, (I3 - mean ratio) / I3 x 100: its standard error is 100 / I3 times the ratios' mean's
    assert se["human_error_reduction"] == pytest.approx(100 * ratios.std(ddof=1) / np.sqrt(n) / 0.2)
    # the published figures are those of the summary path (the games reduced where they are played)
    plain = simulate_point(3, durations, model, n, point_seed(1, 3, durations, 0))
    assert (plain.c3_mean, plain.c1_std, plain.time_improvement, plain.human_error_reduction) == (
        row["c3_mean"], row["c1_std"], row["time_improvement"], row["human_error_reduction"])
    assert run_app(["simulate", "--cubes", "3", "--ratio", "3", "--games", str(n), "--i1", "0.5", "--i2", "0.3"]) == 0
    low, high = row["interval_95"]["time_improvement"]
    assert (f"time improvement {row['time_improvement']:.2f} % (se {ti_se:.2f}, 95 % [{low:.2f}, {high:.2f}])"
            in capsys.readouterr().out)

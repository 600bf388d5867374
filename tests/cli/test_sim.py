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

"""``hrcopt decide``, ``tree`` and ``replay`` on the paper's numbers (Figure 4, Table 3), and their
bad input: one line on stderr, exit 2."""

from __future__ import annotations

import json

import pytest

from tests.conftest import cli_json, run_cli


def test_cli_decide_json():
    doc = cli_json("decide", "--case", "C2", "--human-action", "g", "--human-time", "20", "--robot-time", "60")
    assert doc["case"] == "C2" and doc["human_action"] == "g" and doc["robot_action"] == "w"
    assert doc["utilities"]["g"] == pytest.approx(-1.333333) and doc["utilities"]["w"] == 0.0
    doc = cli_json("decide", "--case", "C3", "--human-action", "g", "--human-time", "15", "--robot-time", "45",
                   "--i1", "0.8", "--i2", "0.1")
    assert doc["robot_action"] == "w" and doc["t_C2"] == 25.0 and doc["t_C1"] == pytest.approx(34.4118)


def test_cli_replay_table3():
    doc = cli_json("replay", "--case", "C2", "--human-actions", "b,g,g", "--human-time", "20", "--robot-time", "60,20,60")
    assert doc["total_time"] == 140 and len(doc["iterations"]) == 3
    assert doc["iterations"][1] == {"human": "g", "robot": "w", "time": 40.0}
    doc = cli_json("replay", "--case", "C1", "--human-actions", "b,g,g", "--human-time", "20", "--robot-time", "60,20,60",
                   "--cubes", "2")
    assert doc["total_time"] == 160 and len(doc["iterations"]) == 2


def test_cli_tree_formats():
    text = run_cli("tree", "--case", "C1", "--human-time", "20", "--robot-time", "60")
    assert text.returncode == 0 and "(4.00, 1.33)" in text.stdout and "* robot: c  -> (-4.00, 1.33)" in text.stdout
    dot = run_cli("tree", "--case", "C2", "--format", "dot")
    assert dot.stdout.startswith("digraph") and "shape=ellipse" in dot.stdout
    doc = json.loads(run_cli("tree", "--case", "C2", "--format", "json").stdout)
    assert doc["root"]["chosen"] == "g" and doc["root"]["children"][0]["chosen"] == "w"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["decide", "--case", "C9", "--human-action", "g"], "unknown metric set 'C9'"),
        (["decide", "--human-action", "q"], "unknown human action 'q'"),
        (["decide", "--human-action", "g", "--human-time", "-3"], "'-3'"),
        (["decide", "--human-action", "g", "--robot-time", "fast"], "'fast'"),
        (["decide", "--human-action", "g", "--case", "C3", "--i1", "0.9", "--i2", "0.2"], "I1 + I2 must be <= 1"),
        (["decide", "--human-action", "g", "--case", "C3", "--i1", "-0.1", "--i2", "0.2"], "I1 must be a probability"),
        (["decide", "--human-action", "g", "--case", "C3"], "reads t_C1, t_C2 (Eq. 15)"),
        (["tree", "--format", "svg"], "unknown format 'svg'"),
        (["replay", "--human-actions", "g,w", "--cubes", "5"], "does not complete a 5-cube puzzle"),
    ],
)
def test_cli_bad_input_one_line_exit_2(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2
    assert needle in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1



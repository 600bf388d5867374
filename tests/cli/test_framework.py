"""``hrcopt decide``, ``tree`` and ``replay`` on the paper's numbers (Figure 4, Table 3), ``decide
--scenario`` in every state of the handover line, and their bad input: one line on stderr,
exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from hrcopt.cli.main import run_app
from hrcopt.core import write_state
from hrcopt.scenario import load_scenario
from hrcopt.service import create_app
from tests.conftest import cli_json, run_cli


def test_cli_decide_json():
    doc = cli_json("decide", "--case", "C2", "--human-action", "g", "--human-time", "20", "--robot-time", "60")
    assert doc["case"] == "C2" and doc["human_action"] == "g" and doc["robot_action"] == "w"
    assert doc["utilities"]["g"] == pytest.approx(-1.333333) and doc["utilities"]["w"] == 0.0
    doc = cli_json("decide", "--case", "C3", "--human-action", "g", "--human-time", "15", "--robot-time", "45",
                   "--i1", "0.8", "--i2", "0.1")
    assert doc["robot_action"] == "w" and doc["t_C2"] == 25.0 and doc["t_C1"] == pytest.approx(34.4118)


HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


def test_cli_decide_in_every_state_of_a_scenario_task_is_the_tabulated_policy_and_the_services_answer(capsys, tmp_path):
    """``hrcopt decide --scenario --state --given`` in every state an iteration of the handover
    starts from (tabulate's) after each worker action the cobot then answers: the cobot's
    action of the robot's policy over the task's table, and the very document POST /v1/decide
    answers for the same state (one codec, one decision document)."""
    scenario = load_scenario(HANDOVER)
    table = scenario.task.table
    policy = scenario.policy("fast")
    service = TestClient(create_app(tmp_path / "study.sqlite", "experimenter-secret-token", robot_delay_s=0.0,
                                    scenarios=[HANDOVER]))
    checked = 0
    for node in table.decisions:
        state = write_state(scenario.task, table.states[table.node_state[node]])
        given = table.turns[node].given
        assert run_app(["decide", "--scenario", str(HANDOVER), "--case", "fast", "--state", json.dumps(state),
                        "--given", json.dumps(given), "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert (doc["agent"], doc["action"]) == ("cobot", table.legal[node][policy[node]]), (state, given)
        answer = service.post("/v1/decide", json={"task": "handover", "metrics": "fast", "given": given, "state": state})
        assert answer.json() == doc
        # a tie says so, with each tied branch's utility: wait and hand_tool (G = 0: U = 0) after a fasten, tool not in hand
        tied = given == {"worker": "fasten"} and not state["tool_ready"]
        assert doc["tie"] == ({"rule": "first", "branches": {"wait": 0.0, "hand_tool": 0.0}} if tied else None), (state, given)
        checked += 1
    assert checked == 15
    # the file's own metric set is the default; the text names the action chosen
    assert run_app(["decide", "--scenario", str(HANDOVER), "--state", '{"done": 1, "tool_ready": true}',
                    "--given", '{"worker": "wait"}']) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == 'handover, metrics fast, state {"done": 1, "tool_ready": true}: after worker wait -> cobot help'
    assert run_app(["decide", "--scenario", str(HANDOVER), "--given", '{"worker": "fasten"}']) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "  tie: wait U=0 = hand_tool U=0; rule first chose wait"


def test_policy_and_policy_files_from_the_command_line(capsys, tmp_path):
    """``hrcopt policy --json`` is the policy table; read back by ``simulate --policy`` it is
    the fast cobot again (the same exact time); the CSV has one row per decision."""
    assert run_app(["policy", str(HANDOVER), "--json"]) == 0
    text = capsys.readouterr().out
    doc = json.loads(text)
    table = load_scenario(HANDOVER).policy_table("fast")
    assert doc["robot"] == "fast" and doc["decisions"] == table.document()["decisions"]
    saved = tmp_path / "mine.json"
    saved.write_text(text)
    assert run_app(["simulate", str(HANDOVER), "--policy", str(saved), "--metrics", "fast", "--exact", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)["results"]
    assert results["mine"]["mean"] == results["fast"]["mean"] == pytest.approx(56.470588, abs=1e-6)
    assert run_app(["compare", str(HANDOVER), "--policy", str(saved), "--metrics", "plain", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["expected_time"]["mine"] == results["fast"]["mean"]
    assert run_app(["policy", str(HANDOVER), "--metrics", "optimal", "--csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 + 15 and lines[0].endswith("agent,action,expected_cost_help,expected_cost_wait,"
                                                      "expected_cost_hand_tool,expected_cost_fix,tie")
    assert run_app(["simulate", str(HANDOVER), "--policy", str(tmp_path / "none.json")]) == 2
    assert "--policy: expected an existing policy file" in capsys.readouterr().err


@pytest.mark.parametrize("args, needle", [
    (["--state", '{"done": 4}'], "done must be an integer in 0..3, got 4"),
    (["--state", "[1]"], '--state: expected a JSON object, e.g. {"done": 1}, got \'[1]\''),
    (["--state", "{done"], "--state: expected a JSON object"),
    (["--given", '{"worker": 3}'], "--given: expected an action name for each agent"),
    (["--given", '{"worker": "run"}'], "cannot play 'run' now; legal actions: fasten, wait, drop"),
    (["--given", '{"worker": "wait"}', "--human-action", "g"], "--human-action: expected no puzzle option with --scenario"),
    (["--given", '{"worker": "wait"}', "--case", "C9"], "unknown metric set 'C9'"),
])
def test_cli_decide_in_a_scenario_task_refuses_bad_input_naming_it(capsys, args, needle):
    assert run_app(["decide", "--scenario", str(HANDOVER), *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_cli_decide_state_and_given_need_a_scenario(capsys):
    assert run_app(["decide", "--human-action", "g", "--state", '{"placed": 1}']) == 2
    assert "--state: expected --scenario FILE for this option" in capsys.readouterr().err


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


def test_cli_tree_of_the_whole_task():
    """--iterations D: the task's tree over D iterations; with the horizon worth the optimal
    expected time to complete, the root's value is the optimal robot's (hrcopt optimize)."""
    args = ("--human-time", "15", "--robot-time", "45", "--i1", "0.6", "--i2", "0.2", "--cubes", "3")
    doc = json.loads(run_cli("tree", "--iterations", "2", "--format", "json", *args).stdout)
    optimal = cli_json("optimize", "--cubes", "3", "--ratio", "3", "--i1", "0.6", "--i2", "0.2")
    assert doc["value"] == pytest.approx(doc["optimal_value"], rel=1e-10)
    assert doc["value"] == pytest.approx(optimal["expected_time"]["optimal"], rel=1e-9)
    assert doc["nodes"]["nodes"] == doc["nodes"]["chance"] + doc["nodes"]["decision"] + doc["nodes"]["leaves"]
    # after a human pass (0 s), passing too costs nothing and leaves the state as it was
    assert doc["first_iteration"] == {"human g": "w", "human w": "w", "human b": "c"}
    zero = json.loads(run_cli("tree", "--iterations", "1", "--format", "json", "--horizon", "zero", *args).stdout)
    # one iteration and nothing after it: the robot passes unless it must correct (Table 2, immediate)
    assert zero["value"] == pytest.approx(0.6 * 15 + 0.2 * 0 + 0.2 * (15 + 45))
    text = run_cli("tree", "--iterations", "3", *args)
    assert text.returncode == 0 and "expected cost from the start" in text.stdout and "robot's choices" in text.stdout


def test_cli_tree_of_a_scenario_file_equals_the_puzzle():
    """A scenario file's trees: the shipped C3 file is the puzzle with t_h = 20 s, t_r = 60 s and
    the human (0.6, 0.3, 0.1); its whole-task tree has the built-in puzzle's value and size, and
    the value of the optimal robot of ``hrcopt optimize`` on the same file."""
    puzzle = json.loads(run_cli("tree", "--iterations", "3", "--format", "json", "--human-time", "20", "--robot-time", "60",
                                "--i1", "0.6", "--i2", "0.3", "--cubes", "4").stdout)
    doc = json.loads(run_cli("tree", "assembly_c3", "--iterations", "3", "--format", "json").stdout)
    assert doc["scenario"] == "assembly-c3" and doc["nodes"] == puzzle["nodes"]
    assert doc["value"] == pytest.approx(puzzle["value"], rel=1e-12)
    assert doc["first_iteration"] == puzzle["first_iteration"] == {"human g": "w", "human w": "w", "human b": "c"}
    optimal = cli_json("optimize", "assembly_c3")
    assert doc["value"] == pytest.approx(optimal["expected_time"]["optimal"], rel=1e-9)
    smaller = json.loads(run_cli("tree", "assembly_c3", "--iterations", "1", "--format", "json", "--units", "2",
                                 "--horizon", "zero").stdout)
    # one iteration, nothing after it: 0.6 x 20 s + 0.3 x 0 s + 0.1 x (20 + 60) s (a wrong cube is corrected at once)
    assert smaller["value"] == pytest.approx(0.6 * 20 + 0.1 * 80)


def test_cli_tree_of_one_iteration_of_a_scenario_file():
    """Without --iterations, the PIEF tree of the file's first iteration under its metric set
    (or --case): C2's reactions of Eq. 13 (g -> w, w -> g, b -> c), as the built-in C2 robot."""
    doc = json.loads(run_cli("tree", "assembly_c2", "--format", "json").stdout)
    assert doc["metrics"] == "C2"
    assert [c["chosen"] for c in doc["root"]["children"]] == ["w", "g", "c"]
    doc = json.loads(run_cli("tree", "assembly_c2", "--case", "C1", "--format", "json").stdout)
    assert doc["metrics"] == "C1" and [c["chosen"] for c in doc["root"]["children"]] == ["g", "g", "c"]
    text = run_cli("tree", "assembly_c2")
    assert text.returncode == 0 and text.stdout.startswith("scenario assembly-c2, metrics C2, t = 80 s")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["tree", "assembly_c3", "--cubes", "3"], "--cubes: expected an option of a scenario file"),
        (["tree", "--units", "3"], "--units: expected a scenario file"),
        (["tree", "assembly_c3", "--iterations", "2", "--case", "C2"], "minimises --weights"),
        (["tree", "weights_example", "--iterations", "2"], "expected a [task] table"),
        (["tree", "assembly_c3", "--iterations", "2", "--format", "dot"], "a whole-task tree is printed"),
        (["tree", "no_such_file.toml"], "expected an existing scenario file"),
    ],
)
def test_cli_tree_of_a_scenario_file_bad_input(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2 and needle in result.stderr and len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args, needle",
    [
        (["tree", "--iterations", "2"], "give --i1 and --i2"),
        (["tree", "--iterations", "0", "--i1", "0.5", "--i2", "0.2"], "iterations must be an integer >= 1"),
        (["tree", "--iterations", "2", "--i1", "0.5", "--i2", "0.2", "--format", "dot"], "a whole-task tree is printed"),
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



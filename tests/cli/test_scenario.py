"""The command line on scenario files, in-process: ``run``, ``scenarios``, ``metrics``,
``export-efg``, and the multi-turn commands ``simulate``, ``optimize`` and ``compare`` given a
scenario file (the same generic engine as the library), bad input in one stderr line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hrcopt.cli.main import run_app
from hrcopt.tasks.assembly import HumanModel
from hrcopt.scenario import SCENARIO_DIR, load_scenario
from hrcopt.tasks.assembly.points import exact_point
from hrcopt.tasks.assembly import Durations
from tests.cli.test_app import assert_one_line_error

HANDOVER = str(Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_app(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def ok(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    return out


def as_json(capsys, *argv: str):
    return json.loads(ok(capsys, *argv, "--json"))


# -- run, scenarios, metrics, export-efg ----------------------------------------------------------
def test_run_json_c3(capsys):
    doc = as_json(capsys, "run", "assembly_c3")
    assert [d["profile"]["robot"] for d in doc["decisions"]] == ["w", "g", "c"]
    assert doc["quantities"] == {"t_C2": 42.2222, "t_C1": 49.3333}
    sim = doc["simulation"]
    assert sim["games"] == 10000 and sim["metrics"] == ["C3", "C1"] and sim["comparisons"][0]["time_improvement"] > 0


def test_run_text_and_mixed(capsys):
    assert "human take 0.5, hold 0.5; robot take 0.5, hold 0.5" in ok(capsys, "run", "simultaneous_handover")
    text = ok(capsys, "run", "assembly_c3")
    assert "  simulation:\n  assembly-c3 (assembly_c3): 4 units, 10000 paired games, seed 1\n    C3  mean time " in text
    assert "C3 against C1: time improvement" in text


THREE_AGENTS = """
[scenario]
name = "three"
order = "sequential"
iteration_time = 30
method = "pief"
strategy = "spe"
metrics = "plain"
observe = ["worker"]
[[agents]]
name = "worker"
kind = "human"
actions = [{ name = "fasten", duration = 10, progress = 1, units = 1 }, { name = "rest", duration = 0, progress = 0 }]
[[agents]]
name = "cobot"
kind = "robot"
actions = [{ name = "wait", duration = 0, progress = 0 }, { name = "hand_tool", duration = 6, progress = 0 }]
[[agents]]
name = "inspector"
kind = "human"
actions = [{ name = "check", duration = 5, progress = 1, units = 1 }, { name = "skip", duration = 0, progress = 0 }]
[metric_sets.plain]
terms = []
"""


def test_run_names_the_action_a_tie_chose_of_the_agent_that_acts_next(tmp_path):
    """A cobot between two humans ties (wait and hand_tool: G = 0, U = 0) after the worker: the
    tie's line names the cobot's action, never the inspector's after it. The agent not observed
    was once taken from a set, whose order is the string hash's: PYTHONHASHSEED=0 chose check."""
    import os
    import subprocess
    import sys

    path = tmp_path / "three.toml"
    path.write_text(THREE_AGENTS)
    for seed in ("0", "1"):
        done = subprocess.run([sys.executable, "-m", "hrcopt", "run", str(path)], capture_output=True, text=True, timeout=120,
                              env={**os.environ, "PYTHONHASHSEED": seed})
        assert done.returncode == 0, done.stderr
        ties = [line.strip() for line in done.stdout.splitlines() if "tie:" in line]
        assert ties == ["tie: wait U=0 = hand_tool U=0; rule first chose wait"] * 2, (seed, done.stdout)


def test_run_user_file(capsys, tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("""
[scenario]
name = "two-button"
iteration_time = 10
method = "pief"
strategy = "spe"
metrics = "none"
[metric_sets.none]
terms = []
[[agents]]
name = "operator"
kind = "human"
actions = [{ name = "press", duration = 5, progress = 1 }, { name = "idle", duration = 0, progress = 0 }]
[[agents]]
name = "arm"
kind = "robot"
actions = [{ name = "help", duration = 10, progress = 1 }, { name = "idle", duration = 0, progress = 0 }]
""")
    doc = as_json(capsys, "run", str(path))
    assert [d["profile"]["arm"] for d in doc["decisions"]] == ["help", "help"]
    assert_one_line_error(*run(capsys, "simulate", str(path)), f"{path}: task: expected a [task] table")


def test_bad_file_is_one_line_exit_2(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[scenario]\nname = "x"\niteration_time = -1\n')
    line = assert_one_line_error(*run(capsys, "run", str(path)))
    assert line.startswith(f"hrcopt: error: {path}: agents: expected this key to be present")
    path.write_text("[scenario\n")
    assert_one_line_error(*run(capsys, "run", str(path)), "expected valid TOML")


def test_run_calls_the_checker(capsys, tmp_path):
    """A file whose utilities overflow (Eq. 12: a reward of 1e308) is refused by the iteration checker."""
    (tmp_path / "base").mkdir()
    (tmp_path / "base" / "assembly.toml").write_text((SCENARIO_DIR / "base" / "assembly.toml").read_text())
    path = tmp_path / "overflow.toml"
    path.write_text((SCENARIO_DIR / "assembly_c1.toml").read_text().replace(
        "terms = []", 'terms = [{ metrics = ["time_to_completion"], rule = "constant", parameters = { value = 1e308 } }]'))
    assert_one_line_error(*run(capsys, "run", str(path)), "overflow.toml: metric_sets.C1: expected rewards and utilities "
                          "the checker accepts", "expected finite numbers")


def test_export_efg_and_lists(capsys, tmp_path):
    out = tmp_path / "c2.efg"
    ok(capsys, "export-efg", "assembly_c3", "--metrics", "C2", "-o", str(out))
    from hrcopt.interop.gambit import read_efg

    tree = read_efg(out.read_text())
    assert tree.agents == ("human", "robot") and len(tree.Z) == 9
    assert run(capsys, "export-efg", "simultaneous_handover")[0] == 2
    listed = as_json(capsys, "scenarios")
    assert {"assembly_c1", "assembly_c2", "assembly_c3", "assembly_team", "simultaneous_handover",
            "weights_example"} <= {r["name"] for r in listed}
    catalogue = as_json(capsys, "metrics")
    assert any(m["name"] == "posture" and m["measurable"] for m in catalogue["metrics"])


CELL = str(Path(HANDOVER).with_name("welding_cell.toml"))


def test_metrics_of_a_file_lists_its_declared_metrics_and_its_metric_sets_term_by_term(capsys):
    doc = as_json(capsys, "metrics", CELL)
    assert any(m["name"] == "posture" for m in doc["metrics"])  # the catalogue still
    own = doc["scenario"]
    assert (own["name"], own["source"]) == ("welding_cell", CELL)
    declared = {m["name"]: m for m in own["declared_metrics"]}
    assert list(declared) == ["collision_risk", "close_calls", "peak_exposure"]
    assert {k: declared["collision_risk"][k] for k in ("of", "agents", "unit", "over_iterations", "objective")} == {
        "of": "duration", "agents": ["robot"], "unit": "s", "over_iterations": "sum", "objective": True}
    assert (declared["close_calls"]["of"], declared["close_calls"]["unit"]) == ("count", "moves")
    peak = declared["peak_exposure"]
    assert (peak["over_iterations"], peak["objective"]) == ("max", False) and "largest iteration" in peak["not_objective"]
    sets = {m["name"]: m for m in own["metric_sets"]}
    assert list(sets) == ["plain", "careful"] and sets["careful"]["default"] and not sets["plain"]["default"]
    assert sets["plain"]["terms"] == []
    assert sets["careful"]["terms"] == [{"metrics": ["collision_risk"], "weight": 1.0, "rule": "cases"}]
    shared = {m["name"]: m for m in as_json(capsys, "metrics", HANDOVER)["scenario"]["metric_sets"]}["shared"]
    assert shared["terms"] == [{"metrics": ["time_to_completion"], "weight": 0.6, "rule": "faster-agent-yields"},
                               {"metrics": ["effort"], "weight": 0.4, "rule": "cases"}]
    text = ok(capsys, "metrics", CELL)
    assert " * collision_risk" in text and "additive (sum over iterations)" in text
    line = next(x for x in text.splitlines() if "peak_exposure" in x)
    assert line.startswith("   peak_exposure") and "max (largest iteration)" in line and "in s" in line
    assert next(x for x in text.splitlines() if x.startswith(" > careful")).split()[2:6] == ["1", "x", "collision_risk", "by"]
    assert "reward rules:" in text
    assert_one_line_error(*run(capsys, "metrics", "no_such_file.toml"), "no_such_file.toml")


# -- simulate SCENARIO ----------------------------------------------------------------------------------
def test_simulate_scenario_exact_equals_the_library_and_the_builtin(capsys):
    """``hrcopt simulate assembly_c3.toml --exact`` with the paper's durations for 3 cubes, 1:3 and
    the human (0.6, 0.3): the built-in point's exact numbers."""
    doc = as_json(capsys, "simulate", "assembly_c3", "--exact", "--units", "3", "--durations",
                  "human.g=15,human.b=15,robot.g=45,robot.c=45", "--iteration-time", "60")
    point = exact_point(3, Durations.from_ratio(3), HumanModel(0.6, 0.3))
    assert doc["metrics"] == ["C3", "C1"] and doc["games"] is None and doc["exact"]
    assert doc["results"]["C3"]["mean"] == pytest.approx(point.c3_mean, abs=1e-9)
    assert doc["results"]["C1"]["std"] == pytest.approx(point.c1_std, abs=1e-9)
    [row] = doc["comparisons"]
    assert row["time_improvement"] == pytest.approx(point.time_improvement, abs=1e-9)
    assert row["human_error_reduction"] == pytest.approx(point.human_error_reduction, abs=1e-9)


def test_simulate_scenario_says_eq17_is_a_ratio_to_i3_and_prints_the_change_in_human_errors(capsys):
    """Eq. 17 compares the first robot's error ratio with I3, not with the second robot: two
    robots with the same policy (C3 and C1 for 2 cubes, 1:1, I1 = 0.9, I2 = 0: both give 1/9 errors
    per task) have a 48.24 % Eq. 17 ratio and no change in human errors; on 3 cubes, 1:3, C3 makes
    1/9 more errors per task than C1 (1/3 against 2/9, Sec. 5.4.4.2's trade of errors for time)."""
    same = ok(capsys, "simulate", "assembly_c3", "--exact", "--units", "2", "--metrics", "C3,C1", "--behaviour",
              "human.g=0.9,human.w=0,human.b=0.1", "--durations", "human.g=15,human.b=15,robot.g=15,robot.c=15",
              "--iteration-time", "30").splitlines()
    assert same[-2:] == ["  C3 against C1: time improvement 0.00 % (Eq. 16)",
                         "  C3: Eq. 17 ratio to I3 48.24 %; human errors per task, C3 - C1: +0.0000 (+0.00 %)"]
    args = ("simulate", "assembly_c3", "--exact", "--units", "3", "--metrics", "C3,C1", "--behaviour", "human.g=0.9,human.w=0,human.b=0.1")
    more = ok(capsys, *args).splitlines()
    assert more[-1] == "  C3: Eq. 17 ratio to I3 23.45 %; human errors per task, C3 - C1: +0.1111 (+50.00 %)"
    [row] = as_json(capsys, *args)["comparisons"]
    assert row["human_errors_change"] == pytest.approx(1 / 3 - 2 / 9, abs=1e-12)
    assert row["human_errors_change_pct"] == pytest.approx(50.0, abs=1e-9)
    assert "reduction" not in " ".join(same + more)


def test_simulate_scenario_monte_carlo_is_the_paired_engine(capsys):
    doc = as_json(capsys, "simulate", "assembly_c2", "--metrics", "C2,C1", "--games", "300", "--seed", "4",
                  "--behaviour", "human.g=0.5,human.w=0.4,human.b=0.1")
    s = load_scenario("assembly_c2").with_behaviour("human", {"g": 0.5, "w": 0.4, "b": 0.1})
    played = s.simulate(["C2", "C1"], 300, 4)
    assert doc["games"] == 300 and doc["seed"] == 4
    for name in ("C2", "C1"):
        mean, std, low, high = played[name].summary()
        r = doc["results"][name]
        assert {k: r[k] for k in ("mean", "std", "min", "max", "human_errors", "error_ratio", "measures")} == {
            "mean": mean, "std": std, "min": low, "max": high, "human_errors": pytest.approx(float(played[name].errors.mean())),
            "error_ratio": pytest.approx(played[name].error_ratio), "measures": {}}
        # every Monte Carlo figure: the standard error of its mean (sample std / sqrt(n)) and mean +/- 1.96 of them
        for figure, values in (("mean", played[name].time), ("human_errors", played[name].errors)):
            se = values.std(ddof=1) / np.sqrt(300)
            assert r["standard_error"][figure] == pytest.approx(se, rel=1e-12)
            assert r["interval_95"][figure] == pytest.approx([values.mean() - 1.959964 * se, values.mean() + 1.959964 * se])
    [row] = doc["comparisons"]
    x, y = played["C2"].time, played["C1"].time  # Eq. 16 on the pairs, its standard error by the delta method
    d = x / y.mean() - x.mean() * y / y.mean() ** 2
    assert row["time_improvement"] == pytest.approx((y.mean() - x.mean()) / y.mean() * 100)
    assert row["standard_error"]["time_improvement"] == pytest.approx(100 * d.std(ddof=1) / np.sqrt(300), rel=1e-9)
    low, high = row["interval_95"]["time_improvement"]
    assert low < row["time_improvement"] < high
    change = played["C2"].errors - played["C1"].errors  # the paired difference of the human errors per task
    assert row["human_errors_change"] == pytest.approx(change.mean())
    assert row["standard_error"]["human_errors_change"] == pytest.approx(change.std(ddof=1) / np.sqrt(300), rel=1e-9)
    text = ok(capsys, "simulate", "assembly_c2", "--metrics", "C2", "--games", "300", "--seed", "4")
    assert text.startswith("assembly-c2 (assembly_c2): 4 units, 300 paired games, seed 4\n  C2  mean time ")


def test_simulate_scenario_with_weights_and_the_files_simulation_table(capsys):
    doc = as_json(capsys, "simulate", "assembly_c3", "--exact", "--metrics", "C3,C2", "--weights", "time=1")
    assert doc["metrics"] == ["C3[time_to_completion=1]", "C2[time_to_completion=1]"]
    default = as_json(capsys, "simulate", "assembly_c3", "--games", "200")
    assert default["games"] == 200 and default["seed"] == 1  # the file's seed, the given number of games


def test_the_puzzle_forms_keep_working(capsys):
    doc = as_json(capsys, "simulate", "--cubes", "2", "--ratio", "2", "--i1", "0.5", "--i2", "0.3", "--exact")
    assert doc["cubes"] == 2 and len(doc["rows"]) == 1
    out = ok(capsys, "optimize", "--cubes", "2", "--ratio", "3", "--i1", "0.6", "--i2", "0.3")
    assert "gap C3 -> optimum" in out


# -- optimize SCENARIO ----------------------------------------------------------------------------------
def test_optimize_scenario_equals_the_builtin_optimum(capsys):
    doc = as_json(capsys, "optimize", "assembly_c3", "--units", "4", "--durations", "human.g=15,human.b=15,robot.g=75,robot.c=75",
                  "--behaviour", "human.g=0.5,human.w=0.3,human.b=0.2")
    puzzle = as_json(capsys, "optimize", "--cubes", "4", "--ratio", "5", "--i1", "0.5", "--i2", "0.3")
    for name in ("C1", "C2", "C3", "optimal"):
        assert doc["expected_time"][name] == pytest.approx(puzzle["expected_time"][name], abs=1e-9)
    ours = {(r["state"]["done"], r["state"]["wrong_cube"], r["observed"]["human"]): r["action"] for r in doc["policy"]}
    theirs = {(r["cubes_placed"], r["wrong_cube"], r["human_action"]): r["robot_action"] for r in puzzle["policy"]}
    assert ours == theirs
    text = ok(capsys, "optimize", "assembly_c3", "--units", "2")
    assert "optimal policy (state at the iteration's start; actions observed -> robot):\n  done 0: human g -> " in text


def test_optimize_scenario_weight_sweep(capsys):
    docs = as_json(capsys, "optimize", "assembly_c3", "--weights", "time=1", "--weights", "human_errors=1,time=0.0001")
    assert [d["objective"] for d in docs] == [{"time_to_completion": 1.0},
                                              {"number_of_human_errors": 1.0, "time_to_completion": 0.0001}]
    careful, fast = docs[1], docs[0]
    assert careful["expected_human_errors"]["optimal"] < fast["expected_human_errors"]["optimal"]
    assert careful["expected_cost"]["optimal"] <= min(careful["expected_cost"].values()) + 1e-9


# -- compare SCENARIO ------------------------------------------------------------------------------------
def test_compare_scenario_metrics_and_optimal(capsys):
    doc = as_json(capsys, "compare", "assembly_team", "--metrics", "C1,C2,optimal")
    assert doc["robots"] == ["C1", "C2", "optimal"]
    assert doc["expected_cost"]["optimal"] <= min(doc["expected_cost"]["C1"], doc["expected_cost"]["C2"]) + 1e-9
    s = load_scenario("assembly_team")
    exact = s.evaluate(["C1", "C2"])
    assert doc["expected_time"]["C2"] == exact["C2"].mean and doc["std_time"]["C1"] == exact["C1"].std
    text = ok(capsys, "compare", "assembly_team", "--metrics", "C1,optimal")
    assert "  gap C1 -> optimal: " in text


def test_compare_scenario_weight_sweep_goes_through_with_weights(capsys):
    """Each --weights makes every metric set MetricSet.with_weights(...) and is the objective."""
    docs = as_json(capsys, "compare", "assembly_c3", "--metrics", "C2,optimal", "--weights", "time=1",
                   "--weights", "time=0.5")
    assert [d["robots"] for d in docs] == [["C2[time_to_completion=1]", "optimal"],
                                           ["C2[time_to_completion=0.5]", "optimal"]]
    c2 = load_scenario("assembly_c3").evaluate(["C2"])["C2"]
    second = docs[1]
    name = "C2[time_to_completion=0.5]"
    assert second["expected_time"][name] == c2.mean  # Eq. 13 at half weight decides as Eq. 13
    assert second["expected_cost"][name] == pytest.approx(0.5 * c2.mean)
    assert second["expected_cost"]["optimal"] <= second["expected_cost"][name]


@pytest.mark.parametrize("argv, name, reads", [
    (["compare", HANDOVER, "--metrics", "shared,fast", "--weights", "time=1,number_of_actions=1"],
     "shared", "time_to_completion, effort"),
    (["compare", HANDOVER, "--metrics", "fast", "--weights", "time=1,effort=1"],
     "fast", "time_to_completion"),
    (["simulate", "assembly_c3", "--exact", "--weights", "time=1"], "C1", "none (R = 1)"),
])
def test_a_weight_no_term_reads_is_refused_naming_the_set_and_its_metrics(capsys, argv, name, reads):
    """A weight on a metric that no term of the set reads would change no decision: before, the
    metric was added as measured-only and the robots only relabelled; now --weights refuses it."""
    assert_one_line_error(*run(capsys, *argv), "--weights", f"metric set {name!r} has no term whose rule reads",
                          f"(the metrics its terms read: {reads})")


BAD = [
    (["simulate", "assembly_c3", "--cubes", "3"], ["--cubes", "scenario file"]),
    (["simulate", "--units", "3"], ["--units", "a scenario file"]),
    (["simulate", "assembly_c3", "--metrics", "C1,C2,C1"], ["assembly_c3: metric_sets", "different metric sets"]),
    (["simulate", "assembly_c3", "--start", "[1]"], ["--start", "JSON object"]),
    (["simulate", "assembly_c3", "--start", '{"done": 4}'], ["assembly_c3: start", "not complete"]),
    (["simulate", "assembly_c3", "--metrics", "C9"], ["assembly_c3: metric_sets", "C9"]),
    (["simulate", "assembly_c3", "--units", "0"], ["assembly_c3: task.units: expected an integer in 1..1000000"]),
    (["simulate", "assembly_c3", "--durations", "robot.g=-4"], ["assembly_c3: agents[1].actions[0].duration"]),
    (["simulate", "assembly_c3", "--durations", "robot.x=4"], ["durations.robot: expected an action of 'robot'"]),
    (["simulate", "assembly_c3", "--durations", "robotg=4"], ["--durations: expected agent.action=value"]),
    (["simulate", "assembly_c3", "--behaviour", "human.g=0.7"], ["assembly_c3: behaviour.human: expected probabilities that sum to 1"]),
    (["simulate", "assembly_c3", "--behaviour", "robot.g=1"], ["behaviour.robot: expected a human agent"]),
    (["simulate", "assembly_c3", "--games", "0"], ["games"]),
    (["simulate", "assembly_c3", "--weights", "speed=1"], ["speed"]),
    (["simulate", "nowhere.toml"], ["nowhere.toml: expected an existing scenario file"]),
    (["optimize", "assembly_c3", "--i1", "0.5"], ["--i1", "scenario file"]),
    (["optimize", "--cubes", "3"], ["--ratio", "for the puzzle, or a scenario file"]),
    (["optimize", "--cubes", "3", "--ratio", "2", "--i1", "0.5", "--i2", "0.2", "--weights", "time=1", "--weights", "time=0.5"],
     ["--weights", "one objective for the puzzle"]),
    (["optimize", "assembly_c3", "--weights", "posture=1"], ["posture"]),
    (["compare", "assembly_c3", "--ratios", "5"], ["--ratios", "scenario file"]),
    (["compare", "--metrics", "C1"], ["--metrics", "a scenario file"]),
    (["compare", "assembly_c3", "--metrics", "C1,C1"], ["--metrics: expected each metric set once"]),
]


@pytest.mark.parametrize("argv, mentions", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, mentions):
    assert_one_line_error(*run(capsys, *argv), *mentions)

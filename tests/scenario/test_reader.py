"""Reading scenario files: every mistake is refused with a ScenarioError naming the file, the key
and what was expected, including those that would otherwise give a silent wrong answer (an
action that does not exist, a G outside {-1, 0, 1}, quantities that depend on themselves)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrcopt.errors import ScenarioError
from hrcopt.humans.population import PopulationModel, population_document
from hrcopt.scenario import load_scenario, parse_scenario, read_document, run_document, shipped_scenarios
from hrcopt.tasks import TASKS, get_task
from tests.scenario.helpers import assembly_doc, shipped_doc


def refused(doc: dict, source: str = "bad.toml") -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, source)
    message = str(info.value)
    assert "\n" not in message, message
    return message


def test_shipped_scenarios_all_load_and_run():
    names = set(shipped_scenarios())
    assert {"assembly_c1", "assembly_c2", "assembly_c3", "assembly_team"} <= names
    for name in names:
        run_document(load_scenario(name))


def _when(doc, agent=1, action=0, case=0, k=0):
    return doc["agents"][agent]["actions"][action]["progress_cases"][case]["when"][k]


BAD = [
    (lambda d: d["scenario"].pop("method"), "scenario.method"),
    (lambda d: d["scenario"].update(method="minimax"), "scenario.method"),
    (lambda d: d["scenario"].update(strategy="spe", method="normal-form"), "scenario.strategy"),
    (lambda d: d["scenario"].update(order="simultaneous"), "scenario.method"),
    (lambda d: d["scenario"].update(iteration_time=0), "scenario.iteration_time"),
    (lambda d: d["agents"][0]["actions"][0].update(duration=-1), "agents[0].actions[0].duration"),
    (lambda d: d["agents"][0]["actions"][0].update(duration=0), "agents[0].actions[0].duration"),
    (lambda d: d["agents"][0]["actions"][0].update(progress=2), "agents[0].actions[0].progress"),
    (lambda d: d["agents"][1]["actions"][0]["progress_cases"][0].update(value=0.5),
     "agents[1].actions[0].progress_cases[0].value"),
    (lambda d: d["agents"][1]["actions"][0].update(speed=3), "agents[1].actions[0].speed"),
    (lambda d: _when(d).update(op="=~"), "agents[1].actions[0].progress_cases[0].when[0].op"),
    (lambda d: _when(d).update(left="G(previous)"), "agents[1].actions[0].progress_cases[0].when[0].left"),
    (lambda d: _when(d).update(left="__import__('os')"), "agents[1].actions[0].progress_cases[0].when[0].left"),
    (lambda d: _when(d).update(left="quantity(t_C1)", right=1), "agents[1].actions[0].progress_cases[0].when[0].left"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(weight=2), "metric_sets.C3.terms[0].weight"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(metrics=["speed"]), "metric_sets.C3.terms[0].metrics[0]"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(rule="eq99"), "metric_sets.C3.terms[0].rule"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0]["rule"]["cases"][0]["when"][1].update(left="done"),
     "metric_sets.C3.terms[0].rule.cases[0].when[1].left"),
    (lambda d: d["behaviour"]["human"].update(g=0.9), "behaviour.human"),
    (lambda d: d["behaviour"]["human"].update(x=0.0), "behaviour.human.x"),
    (lambda d: d["behaviour"].update(robot={"g": 1.0}), "behaviour.robot"),
    (lambda d: d["quantities"].pop("t_C1"), "metric_sets.C3"),
    (lambda d: d["quantities"].update(t_C1={"expected_time_per_unit": "C7"}), "quantities.t_C1.expected_time_per_unit"),
    (lambda d: d.pop("behaviour"), "behaviour.human"),
    (lambda d: d["simulation"].update(games=0), "simulation.games"),
    (lambda d: d["simulation"].update(cubes=3), "simulation.cubes"),
    (lambda d: d["simulation"].update(baseline="C7"), "simulation.baseline"),
    (lambda d: d["scenario"].update(metrics="C9"), "scenario.metrics"),
    (lambda d: d["scenario"].update(observe=["robot"]), "scenario.observe"),
    # the [task] table
    (lambda d: d["task"].update(units=0), "task.units"),
    (lambda d: d["task"].update(units=2.5), "task.units"),
    (lambda d: d["task"].update(flags=["wrong cube"]), "task.flags[0]"),
    (lambda d: d["task"].update(flags=["wrong_cube", "wrong_cube"]), "task.flags[1]"),
    (lambda d: d["task"].update(flags=["wrong_cube", "done"]), "task.flags[1]"),  # a state is written {"done": ...}
    (lambda d: d["task"].update(colour="red"), "task.colour"),
    (lambda d: d["task"]["effects"].update(nobody={"g": {"done": 1}}), "task.effects.nobody"),
    (lambda d: d["task"]["effects"]["human"].update(x={"done": 1}), "task.effects.human.x"),
    (lambda d: d["task"]["effects"]["human"]["g"].update(done=9), "task.effects.human.g.done"),
    (lambda d: d["task"]["effects"]["human"]["b"].update(set=["misplaced"]), "task.effects.human.b.set[0]"),
    (lambda d: d["task"]["effects"]["human"]["b"].update(clear=["wrong_cube"]), "task.effects.human.b"),
    (lambda d: d["task"]["effects"]["robot"]["c"]["cases"][0].update(value=1), "task.effects.robot.c.cases[0].value"),
    (lambda d: d["task"]["legal"]["robot"]["g"][0].update(left="a(previous)", right="b"), "task.legal.robot.g[0].left"),
    (lambda d: d["task"]["legal"]["robot"]["g"][0].update(left="flag(tool)"), "task.legal.robot.g[0].left"),
    (lambda d: d["task"]["legal"]["robot"].update(q=[]), "task.legal.robot.q"),
    (lambda d: d["task"]["complete"][1].update(right="b"), "task.complete[1].right"),
    (lambda d: d["task"].update(effects={"human": {"b": {"set": ["wrong_cube"]}}}), "task.effects"),
    # a task that cannot be played or completed
    (lambda d: d["task"]["legal"]["robot"].update(c=[{"left": "flag(wrong_cube)", "op": "==", "right": 0}]), "task.legal"),
    (lambda d: d["task"].update(complete=[{"left": "done", "op": ">=", "right": 0}]), "task.complete"),
    (lambda d: d["task"].update(flags=["wrong_cube", "never"], complete=[{"left": "flag(never)", "op": "==", "right": 1}]),
     "task"),
]


@pytest.mark.parametrize("mutate, key", BAD, ids=[key for _, key in BAD])
def test_bad_files_name_file_and_key(mutate, key):
    doc = assembly_doc("C3")
    mutate(doc)
    message = refused(doc)
    assert message.startswith(f"bad.toml: {key}: expected "), message


# -- no silent wrong answers -------------------------------------------------------------------
def test_a_rule_naming_an_action_that_does_not_exist_is_refused():
    """A comparison with an action no agent has would never hold: the robot would be rewarded as
    if the rule were not there. Refused, naming the file, the key and the action."""
    doc = assembly_doc("C2")
    doc["metric_sets"]["C2"]["terms"][0]["rule"]["cases"][0]["when"].append({"left": "a(other)", "op": "==", "right": "drop"})
    message = refused(doc)
    assert message.startswith("bad.toml: metric_sets.C2.terms[0].rule.cases[0].when[3].right: expected an action of ")
    assert "'drop'" in message


def test_progress_cases_naming_an_action_that_does_not_exist_are_refused():
    doc = assembly_doc("C1")
    _when(doc).update(right="B")  # a typo: the human's error is 'b'
    message = refused(doc)
    assert message.startswith("bad.toml: agents[1].actions[0].progress_cases[0].when[0].right: expected an action of 'human' "
                              "(b, g, w)"), message
    assert message.endswith("got 'B'")


def test_a_term_on_an_agent_that_never_precedes_is_refused():
    doc = assembly_doc("C1")
    doc["agents"][0]["actions"][0]["progress_cases"] = [{"value": -1, "when": [{"left": "a(previous)", "op": "==", "right": "g"}]}]
    message = refused(doc)
    assert message.startswith("bad.toml: agents[0].actions[0].progress_cases[0].when[0].left: expected a term on an agent "
                              "that acts in the iteration: there is no 'previous' agent for 'human'"), message


def test_loading_calls_the_iteration_checker():
    """Utilities t G R / t_a (Eq. 12) that overflow are refused when the file is read, by the
    checker of :mod:`hrcopt.core.checker` (the values themselves are each valid)."""
    doc = assembly_doc("C1")
    doc["metric_sets"]["C1"]["terms"] = [{"metrics": ["time_to_completion"], "rule": "constant", "parameters": {"value": 1e308}}]
    doc["scenario"]["iteration_time"] = 1e6
    message = refused(doc)
    assert message.startswith("bad.toml: metric_sets.C1: expected rewards and utilities the checker accepts in state "
                              "ScenarioState(done 0/4): utilities at (human:g, robot:g) are (inf, "), message
    assert "expected finite numbers" in message


def test_the_checker_looks_at_every_state_of_the_task():
    """A progress case reading the state is checked in every state the task reaches."""
    doc = assembly_doc("C1")
    doc["metric_sets"]["C1"]["terms"] = [{"metrics": ["time_to_completion"], "rule": "constant", "parameters": {"value": 1e308}}]
    doc["scenario"]["iteration_time"] = 1e6
    for agent in doc["agents"]:  # no action progresses (G = 0: utilities 0) until the human's g does from 2 units done
        for action in agent["actions"]:
            action["progress"] = 0
            action.pop("progress_cases", None)
    doc["agents"][0]["actions"][0]["progress_cases"] = [{"value": 1, "when": [{"left": "done", "op": ">=", "right": 2}]}]
    doc["task"]["effects"]["robot"]["g"] = {"done": 1}
    message = refused(doc)
    assert "in state ScenarioState(done 2/4)" in message, message


@pytest.mark.parametrize("edit, cycle", [
    (lambda d: d["quantities"].update(t_C1={"expected_time_per_unit": "C3"}),
     "cycle C3 -> t_C1 (expected time per unit under C3) -> C3"),
    (lambda d: (d["quantities"].update(t_C1={"expected_time_per_unit": "C4"}, t_C4={"expected_time_per_unit": "C3"}),
                d["metric_sets"].update(C4={"terms": [{"metrics": ["time_to_completion"], "rule": {"cases": [
                    {"value": -1, "when": [{"left": "quantity(t_C4)", "op": "<", "right": 0}]}]}}]})),
     "cycle C3 -> C4 -> t_C4 (expected time per unit under C3) -> C3"),
])
def test_quantities_that_depend_on_themselves_are_refused(edit, cycle):
    doc = assembly_doc("C3")
    edit(doc)
    message = refused(doc, "cycle.toml")
    assert message.startswith("cycle.toml: quantities.t_C"), message
    assert cycle in message, message


def test_unknown_metric_names_are_refused_by_the_catalogue():
    doc = assembly_doc("C2")
    doc["metric_sets"]["C2"]["terms"][0]["metrics"] = ["time"]  # an alias of the command line, not a catalogue name
    assert refused(doc).startswith("bad.toml: metric_sets.C2.terms[0].metrics[0]: expected one of ")


def test_state_terms_need_a_task():
    doc = shipped_doc("weights_example")
    doc["agents"][1]["actions"][0]["progress_cases"][0]["when"][0] = {"left": "done", "op": ">", "right": 0}
    assert refused(doc).startswith("bad.toml: agents[1].actions[0].progress_cases[0].when[0].left: expected a state term "
                                   "only in a multi-turn task")


def test_simulation_needs_a_task():
    doc = shipped_doc("simultaneous_handover")
    doc["simulation"] = {"games": 10, "baseline": "no_metric"}
    assert refused(doc, "x.toml").startswith("x.toml: simulation: expected a [task] table")


# -- files ---------------------------------------------------------------------------------------
def test_load_errors(tmp_path):
    with pytest.raises(ScenarioError, match="nowhere.toml: expected an existing scenario file"):
        load_scenario(tmp_path / "nowhere.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario\nname = 1")
    with pytest.raises(ScenarioError, match="bad.toml: expected valid TOML"):
        load_scenario(bad)
    bad.write_bytes(b"\xff\xfe")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(bad)


def test_loading_a_multi_turn_file_registers_its_task():
    scenario = load_scenario("assembly_c2")
    assert scenario.name in TASKS
    task = get_task("assembly-c2", units=2, durations={"robot": {"g": 30, "c": 30}})
    assert task.units == 2 and task.agents[1].action("g").duration == 30.0
    assert get_task("assembly-c2").units == 4
    assert "C2" in task.metric_sets


def test_a_scenario_may_not_take_a_built_in_task_name(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(f'extends = "{shipped_scenarios()["assembly_c1"]}"\n[scenario]\nname = "gutter"\n')
    with pytest.raises(ScenarioError, match=r"mine.toml: scenario.name: expected a name other than the tasks already"):
        load_scenario(path)
    assert TASKS["gutter"].__name__ == "_gutter"


# -- extends -------------------------------------------------------------------------------------
def _files(folder, **texts):
    for name, text in texts.items():
        path = folder / f"{name}.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return folder


def test_a_file_is_read_over_the_file_it_extends(tmp_path):
    """Tables merged key by key (the file's own keys first), any other value replaced, and the
    base's own base read too, each ``extends`` relative to the folder of the file saying it."""
    _files(tmp_path, **{
        "task/root": 'x = 1\nlist = [1, 2]\n[t]\na = 1\nb = 1\n[t.deep]\nk = "root"\n[sets.A]\nv = 1\n',
        "task/middle": 'extends = "root.toml"\nlist = [3]\n[t]\nb = 2\n[sets.B]\nv = 2\n',
        "leaf": 'extends = "task/middle.toml"\n[t]\nc = 3\n[t.deep]\nj = "leaf"\n[sets.C]\nv = 3\n',
    })
    doc = read_document(tmp_path / "leaf.toml")
    assert doc == {"x": 1, "list": [3], "t": {"a": 1, "b": 2, "c": 3, "deep": {"k": "root", "j": "leaf"}},
                   "sets": {"A": {"v": 1}, "B": {"v": 2}, "C": {"v": 3}}}
    assert list(doc["sets"]) == ["C", "B", "A"]


def test_the_shipped_assembly_files_extend_one_base():
    """C1 and C2 extend the assembly task; C3 extends C2 (whose Eq. 13 it uses) and lists its
    own metric sets first."""
    c1, c2, c3 = (read_document(f"assembly_{c}") for c in ("c1", "c2", "c3"))
    assert c1["agents"] == c2["agents"] == c3["agents"] and c1["task"] == c2["task"] == c3["task"]
    assert [list(d["metric_sets"]) for d in (c1, c2, c3)] == [["C1"], ["C2"], ["C3", "C1", "C2"]]
    assert c3["metric_sets"]["C2"] == c2["metric_sets"]["C2"] and c3["metric_sets"]["C1"] == c1["metric_sets"]["C1"]
    assert "base" not in shipped_scenarios()  # the base is not a scenario of its own
    decisions = [[d["profile"]["robot"] for d in run_document(load_scenario(f"assembly_{c}"))["decisions"]]
                 for c in ("c1", "c2")]
    assert decisions == [["g", "g", "c"], ["w", "g", "c"]]  # Sec. 5.2: C1 and C2's reactions to g, w, b


def test_extends_errors_name_the_file_and_what_was_expected(tmp_path):
    _files(tmp_path, a='extends = "b.toml"\n', b='extends = "sub/c.toml"\n', **{"sub/c": 'extends = "../a.toml"\n'},
           me='extends = "me.toml"\n', lost='extends = "nowhere.toml"\n', number="extends = 3\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "a.toml")
    assert str(info.value) == (f"{tmp_path / 'sub/c.toml'}: extends: expected a file that does not extend this one again "
                               f"(a cycle: {tmp_path / 'a.toml'} -> {tmp_path / 'b.toml'} -> {tmp_path / 'sub/c.toml'} -> "
                               f"{tmp_path / 'a.toml'}), got '../a.toml'")
    with pytest.raises(ScenarioError, match=r"me.toml: extends: expected a file that does not extend this one again"):
        load_scenario(tmp_path / "me.toml")
    with pytest.raises(ScenarioError, match=r"lost.toml: extends: expected an existing scenario file \(its path relative "
                                            r"to the folder of .*lost.toml\), got 'nowhere.toml'"):
        load_scenario(tmp_path / "lost.toml")
    with pytest.raises(ScenarioError, match=r"number.toml: extends: expected a non-empty string, got 3"):
        load_scenario(tmp_path / "number.toml")
    doc = assembly_doc("C1")
    doc["extends"] = "base/assembly.toml"
    assert refused(doc) == ("bad.toml: extends: expected a file read by load_scenario (extends names a file relative to "
                            "the file that says it; a document given as data has no folder), got 'base/assembly.toml'")


def test_a_mistake_in_a_base_is_reported_with_the_files_read(tmp_path):
    base = shipped_scenarios()["assembly_c2"]
    _files(tmp_path, mine=f'extends = "{base}"\n[scenario]\nname = "mine"\niteration_time = -1\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "mine.toml")
    assert str(info.value) == (f"{tmp_path / 'mine.toml'}: scenario.iteration_time: expected a number > 0, got -1 "
                               f"(the file extends {base} -> {base.parent / 'base/assembly.toml'}: the key may be set there)")


def test_a_human_model_named_by_a_base_is_relative_to_the_base(tmp_path):
    model = PopulationModel(("g", "w", "b"), np.array([[4.0, 2.0, 2.0]]))
    (tmp_path / "task").mkdir()
    (tmp_path / "task" / "model.json").write_text(json.dumps(population_document(model)))
    base = shipped_scenarios()["assembly_c2"]
    _files(tmp_path, **{"task/humans": f'extends = "{base}"\n[behaviour]\nhuman = "model.json"\n'},
           mine='extends = "task/humans.toml"\n')
    scenario = load_scenario(tmp_path / "mine.toml")
    assert scenario.behaviour["human"] == pytest.approx({"g": 0.5, "w": 0.25, "b": 0.25})
    assert scenario.with_parameters(units=2).behaviour == scenario.behaviour  # the merged document reads the same again

"""Scenario files: the shipped C1, C2, C3 files give exactly the built-in assembly task's
decisions (Sec. 5.2, Eq. 13-15), and data-driven rules behave as the equations say."""

from __future__ import annotations

import copy
import tomllib

import pytest

from hrcopt.core import UtilityFunction
from hrcopt.errors import ScenarioError
from hrcopt.humans import HumanModel
from hrcopt.humans.model import paper_grid
from hrcopt.scenario import SCENARIO_DIR, load_scenario, parse_scenario, shipped_scenarios
from hrcopt.tasks.assembly import ROBOT_ACTIONS, Durations, robot

RATIOS = (1, 1.5, 2, 3, 4, 5)


def assembly_doc(case: str) -> dict:
    return tomllib.loads((SCENARIO_DIR / f"assembly_{case.lower()}.toml").read_text())


def with_durations(doc: dict, human: float, robot_time: float) -> dict:
    """The document with the paper's simulation durations t_h = {h, 0, h}, t_r = {r, 0, r}."""
    doc = copy.deepcopy(doc)
    for agent in doc["agents"]:
        t = human if agent["kind"] == "human" else robot_time
        for action in agent["actions"]:
            if action["name"] != "w":
                action["duration"] = t
    doc["scenario"]["iteration_time"] = human + robot_time
    return doc


def reactions_and_utilities(scenario) -> tuple[dict, dict]:
    f_u = UtilityFunction()
    it = scenario.iteration()
    ms = scenario.metric_set()
    reactions = {given["human"]: sol.profile["robot"] for given, sol in scenario.decisions()}
    utilities = {h: {r: f_u.action_utilities(it, ms, (h, r))[1] for r in ROBOT_ACTIONS} for h in reactions}
    return reactions, utilities


def test_shipped_scenarios_all_load():
    names = set(shipped_scenarios())
    assert {"assembly_c1", "assembly_c2", "assembly_c3"} <= names
    for name in names:
        load_scenario(name).run()


@pytest.mark.parametrize("case, expected", [
    ("C1", {"g": "g", "w": "g", "b": "c"}),
    ("C2", {"g": "w", "w": "g", "b": "c"}),
])
def test_c1_c2_reactions_of_the_paper(case, expected):
    """Sec. 5.2 and DESIGN.md 2: C1 g->g, w->g, b->c; C2 g->w, w->g, b->c; Figure 4 utilities."""
    scenario = load_scenario(f"assembly_{case.lower()}")
    reactions, utilities = reactions_and_utilities(scenario)
    assert reactions == expected
    # Figure 4: t = 80, t_r = 60 -> robot utilities +-1.33; human +-4.
    assert utilities["b"]["c"] == pytest.approx(80 / 60)
    human_u = {g["human"]: s.utilities[0] for g, s in scenario.decisions()}
    assert human_u == {"g": 4.0, "w": 0.0, "b": -4.0}


@pytest.mark.parametrize("case", ["C1", "C2"])
@pytest.mark.parametrize("ratio", RATIOS)
def test_c1_c2_files_equal_builtin(case, ratio):
    doc = with_durations(assembly_doc(case), 15.0, 15.0 * ratio)
    scenario = parse_scenario(doc, f"assembly_{case}")
    builtin = robot(case, Durations.from_ratio(ratio))
    reactions, utilities = reactions_and_utilities(scenario)
    assert reactions == builtin.reactions
    for h in reactions:
        assert utilities[h] == builtin.decide(h).utilities  # exactly, not approximately


@pytest.mark.parametrize("ratio", RATIOS)
def test_c3_file_equals_builtin_on_the_whole_grid(ratio):
    """All 65 human models of Sec. 5.4.3 x the six ratios: the same t_C1, t_C2 (Eq. 15), the
    same reactions and the same utilities as the built-in C3 robot."""
    base = with_durations(assembly_doc("C3"), 15.0, 15.0 * ratio)
    scenario = parse_scenario(base, "assembly_c3")
    switched = 0
    for model in paper_grid():
        s = scenario.with_behaviour("human", model.probabilities)
        builtin = robot("C3", Durations.from_ratio(ratio), model)
        assert s.quantities("C3") == builtin.quantities
        reactions, utilities = reactions_and_utilities(s)
        assert reactions == builtin.reactions
        for h in reactions:
            assert utilities[h] == builtin.decide(h).utilities
        switched += reactions["g"] == "w"
    if ratio == 1:
        assert switched == 0  # Eq. 13 needs a strictly faster agent: C2 is C1 when t_h = t_r
    else:
        assert 0 < switched < 65  # C3 really chooses between C1 and C2 on the grid


def test_c3_file_default_model_is_c2_like():
    scenario = load_scenario("assembly_c3")
    t = scenario.quantities("C3")
    assert t["t_C2"] < t["t_C1"]
    builtin = robot("C3", Durations((20, 0, 20), (60, 0, 60)), HumanModel(0.6, 0.3))
    assert t == builtin.quantities


def test_c3_eq15_by_hand():
    """Eq. 15 written out (DESIGN.md 2) for I1 = 0.6, I2 = 0.3, t_h = 20, t_r = 60."""
    i1, i2, i3 = 0.6, 0.3, 0.1
    t_c2 = (i1 * (20 + 0) + i2 * (0 + 60) + i3 * (20 + 60)) / (i1 + i2)
    t_c1 = (i1 * (20 + 60) + i2 * (0 + 60) + i3 * (20 + 60)) / (2 * i1 + i2)
    q = load_scenario("assembly_c3").quantities("C3")
    assert q["t_C1"] == round(t_c1, 4) and q["t_C2"] == round(t_c2, 4)


def test_run_document():
    doc = load_scenario("assembly_c3").run()
    assert doc["scenario"] == "assembly-c3"
    assert [d["profile"]["robot"] for d in doc["decisions"]] == ["w", "g", "c"]
    assert set(doc["quantities"]) == {"t_C1", "t_C2"}


def test_quantity_cycle_is_refused():
    doc = assembly_doc("C3")
    doc["quantities"]["t_C1"] = {"expected_time_per_unit": "C3"}
    scenario = parse_scenario(doc, "cycle.toml")
    with pytest.raises(ScenarioError, match=r"cycle.toml: quantities\.t_C1: .*cycle"):
        scenario.run()


def test_static_quantities_drive_eq14():
    """With t_C2 >= t_C1 given as numbers, C3 is C1 (a tie goes to C1)."""
    doc = assembly_doc("C3")
    doc["quantities"] = {"t_C1": 30.0, "t_C2": 30.0}
    del doc["behaviour"], doc["simulation"]
    reactions, _ = reactions_and_utilities(parse_scenario(doc, "tie.toml"))
    assert reactions == {"g": "g", "w": "g", "b": "c"}
    doc["quantities"] = {"t_C1": 30.0, "t_C2": 29.0}
    reactions, _ = reactions_and_utilities(parse_scenario(doc, "c2.toml"))
    assert reactions == {"g": "w", "w": "g", "b": "c"}


def test_catalogue_rule_equals_comparison_table():
    """The catalogue rule 'faster-agent-yields' (Eq. 13 in Python) and the file's comparison
    table give the same utilities."""
    doc = assembly_doc("C2")
    named = copy.deepcopy(doc)
    named["metric_sets"]["C2"]["terms"][0]["rule"] = "faster-agent-yields"
    a, b = parse_scenario(doc, "table"), parse_scenario(named, "named")
    assert reactions_and_utilities(a) == reactions_and_utilities(b)


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["scenario"].pop("method"), "scenario.method"),
    (lambda d: d["scenario"].update(method="minimax"), "scenario.method"),
    (lambda d: d["scenario"].update(strategy="spe", method="normal-form"), "scenario.strategy"),
    (lambda d: d["scenario"].update(order="simultaneous"), "scenario.method"),
    (lambda d: d["scenario"].update(iteration_time=0), "scenario.iteration_time"),
    (lambda d: d["agents"][0]["actions"][0].update(duration=-1), "agents[0].actions[0].duration"),
    (lambda d: d["agents"][0]["actions"][0].update(duration=0), "agents[0].actions[0].duration"),
    (lambda d: d["agents"][1]["actions"][0].update(speed=3), "agents[1].actions[0].speed"),
    (lambda d: d["agents"][1]["actions"][0]["progress_cases"][0]["when"][0].update(op="=~"),
     "agents[1].actions[0].progress_cases[0].when[0].op"),
    (lambda d: d["agents"][1]["actions"][0]["progress_cases"][0]["when"][0].update(left="G(previous)"),
     "agents[1].actions[0].progress_cases[0].when[0].left"),
    (lambda d: d["agents"][1]["actions"][0]["progress_cases"][0]["when"][0].update(left="__import__('os')"),
     "agents[1].actions[0].progress_cases[0].when[0].left"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(weight=2), "metric_sets.C3.terms[0].weight"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(metrics=["speed"]), "metric_sets.C3.terms[0].metrics[0]"),
    (lambda d: d["metric_sets"]["C3"]["terms"][0].update(rule="eq99"), "metric_sets.C3.terms[0].rule"),
    (lambda d: d["behaviour"]["human"].update(g=0.9), "behaviour.human"),
    (lambda d: d["behaviour"]["human"].update(x=0.0), "behaviour.human.x"),
    (lambda d: d["quantities"].pop("t_C1"), "metric_sets.C3"),
    (lambda d: d.pop("behaviour"), "behaviour.human"),
    (lambda d: d["simulation"].update(cubes=0), "simulation.cubes"),
    (lambda d: d["simulation"].update(baseline="C7"), "simulation.baseline"),
    (lambda d: d["scenario"].update(metrics="C9"), "scenario.metrics"),
    (lambda d: d["scenario"].update(observe=["robot"]), "scenario.observe"),
])
def test_bad_files_name_file_and_key(mutate, key):
    doc = assembly_doc("C3")
    mutate(doc)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, "bad.toml")
    message = str(info.value)
    assert message.startswith(f"bad.toml: {key}: expected "), message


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


@pytest.mark.parametrize("case", ["C1", "C2", "C3"])
@pytest.mark.parametrize("ratio, cubes, point", [(3, 3, 0), (5, 4, 40), (1.5, 2, 60), (3, 5, 52)])
def test_simulation_of_the_files_equals_builtin_same_seed(case, ratio, cubes, point):
    """The paired Monte Carlo (Sec. 5.4) of each file's robot against C1 gives exactly the
    built-in robot's point, with the same seed."""
    from hrcopt.sim.points import simulate_point
    from hrcopt.sim.points import case_policy

    model = paper_grid()[point]
    doc = with_durations(assembly_doc("C3"), 15.0, 15.0 * ratio)
    doc["scenario"]["metrics"] = case
    doc["simulation"] = {"cubes": cubes, "games": 2000, "seed": 7, "baseline": "C1"}
    scenario = parse_scenario(doc, "sim.toml").with_behaviour("human", model.probabilities)
    ours = scenario.simulate()
    durations = Durations.from_ratio(ratio)
    policy = case_policy(case, cubes, durations, model)
    builtin = simulate_point(cubes, durations, model, 2000, 7, policy, case_policy("C1", cubes, durations))
    assert {k: v for k, v in ours.items() if k in builtin.row()} == builtin.row()


def test_simulation_needs_an_assembly_shape():
    doc = tomllib.loads((SCENARIO_DIR / "simultaneous_handover.toml").read_text())
    doc["simulation"] = {"cubes": 3, "games": 10, "baseline": "no_metric"}
    with pytest.raises(ScenarioError, match=r"x.toml: simulation: expected an assembly-task scenario"):
        parse_scenario(doc, "x.toml")

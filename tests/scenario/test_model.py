"""The scenario and its task: the shipped C1, C2, C3 files give exactly the built-in robot's
decisions (Sec. 5.2, Eq. 13-15); their quantities are Quantity objects on the rules that read
them, computed by the framework's robot; a [task] table is a task of the core protocol."""

from __future__ import annotations

import itertools

import pytest

from hrcopt.core import State, Task, Turn, UtilityFunction, play_task
from hrcopt.core.task import by_agent, replay
from hrcopt.errors import InvalidGameError, ScenarioError
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.metrics import FixedQuantity, TimePerUnit
from hrcopt.scenario import ScenarioTask, load_scenario, parse_scenario
from hrcopt.tasks.assembly import ROBOT_ACTIONS, AssemblyTask, Durations, robot
from hrcopt.tasks.decisions import FrameworkRobot
from tests.scenario.helpers import assembly_doc, at_ratio

RATIOS = (1, 1.5, 2, 3, 4, 5)


def reactions_and_utilities(scenario) -> tuple[dict, dict]:
    f_u = UtilityFunction()
    it = scenario.iteration()
    ms = scenario.metric_set()
    reactions = {given["human"]: sol.profile["robot"] for given, sol in scenario.decisions()}
    utilities = {h: {r: f_u.action_utilities(it, ms, (h, r))[1] for r in ROBOT_ACTIONS} for h in reactions}
    return reactions, utilities


# -- single-iteration decisions, as before the task existed --------------------------------------
@pytest.mark.parametrize("case, expected", [
    ("C1", {"g": "g", "w": "g", "b": "c"}),
    ("C2", {"g": "w", "w": "g", "b": "c"}),
])
def test_c1_c2_reactions_of_the_paper(case, expected):
    """Sec. 5.2: C1 g->g, w->g, b->c; C2 g->w, w->g, b->c; Figure 4's utilities."""
    scenario = load_scenario(f"assembly_{case.lower()}")
    reactions, utilities = reactions_and_utilities(scenario)
    assert reactions == expected
    assert utilities["b"]["c"] == pytest.approx(80 / 60)  # t = 80, t_r = 60: robot utilities +-1.33, human +-4
    human_u = {g["human"]: s.utilities[0] for g, s in scenario.decisions()}
    assert human_u == {"g": 4.0, "w": 0.0, "b": -4.0}


@pytest.mark.parametrize("case", ["C1", "C2"])
@pytest.mark.parametrize("ratio", RATIOS)
def test_c1_c2_files_equal_builtin(case, ratio):
    scenario = at_ratio(load_scenario(f"assembly_{case.lower()}"), ratio)
    builtin = robot(case, Durations.from_ratio(ratio))
    reactions, utilities = reactions_and_utilities(scenario)
    assert reactions == builtin.reactions
    for h in reactions:
        assert utilities[h] == builtin.decide(h).utilities  # exactly, not approximately


@pytest.mark.parametrize("ratio", RATIOS)
def test_c3_file_equals_builtin_on_the_whole_grid(ratio):
    """All 65 human models of Sec. 5.4.3 x the six ratios: the same t_C1, t_C2 (Eq. 15), the
    same reactions and the same utilities as the built-in C3 robot."""
    scenario = at_ratio(load_scenario("assembly_c3"), ratio)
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


def test_c3_eq15_by_hand():
    """Eq. 15 written out for I1 = 0.6, I2 = 0.3, t_h = 20, t_r = 60."""
    i1, i2, i3 = 0.6, 0.3, 0.1
    t_c2 = (i1 * (20 + 0) + i2 * (0 + 60) + i3 * (20 + 60)) / (i1 + i2)
    t_c1 = (i1 * (20 + 60) + i2 * (0 + 60) + i3 * (20 + 60)) / (2 * i1 + i2)
    q = load_scenario("assembly_c3").quantities("C3")
    assert q == {"t_C1": round(t_c1, 4), "t_C2": round(t_c2, 4)}
    assert q == robot("C3", Durations((20, 0, 20), (60, 0, 60)), HumanModel(0.6, 0.3)).quantities


def test_static_quantities_drive_eq14():
    """With t_C2 >= t_C1 given as numbers, C3 is C1 (a tie goes to C1); no human model needed."""
    doc = assembly_doc("C3")
    doc["quantities"] = {"t_C1": 30.0, "t_C2": 30.0}
    del doc["behaviour"], doc["simulation"]
    scenario = parse_scenario(doc, "tie.toml")
    assert all(isinstance(q, FixedQuantity) for q in scenario.metric_set("C3").quantities)
    assert reactions_and_utilities(scenario)[0] == {"g": "g", "w": "g", "b": "c"}
    doc["quantities"] = {"t_C1": 30.0, "t_C2": 29.0}
    assert reactions_and_utilities(parse_scenario(doc, "c2.toml"))[0] == {"g": "w", "w": "g", "b": "c"}


# -- quantities are Quantity objects on the rules ----------------------------------------------
def test_quantities_are_attached_to_the_rules_that_read_them():
    """Eq. 15 is written once (metrics.rules.TimePerUnit): the file's t_C1 is TimePerUnit of the
    file's own C1; MetricSet.quantities is true, and the framework robot computes it."""
    s = load_scenario("assembly_c3")
    c3 = s.metric_set("C3")
    found = {q.name: q for q in c3.quantities}
    assert set(found) == {"t_C1", "t_C2"}
    assert all(isinstance(q, TimePerUnit) for q in found.values())
    assert found["t_C1"].metrics is s.metric_set("C1") and found["t_C2"].metrics is s.metric_set("C2")
    assert s.metric_set("C1").quantities == () and s.metric_set("C2").quantities == ()
    framework = FrameworkRobot(c3, s.decision_function(), {"human": HumanModel(0.6, 0.3)})
    assert framework.quantities(s.task.initial_state()) == {"t_C2": 42.2222, "t_C1": 49.3333}
    assert not hasattr(s, "expected_time_per_unit")


def test_metric_sets_are_built_in_dependency_order():
    """A metric set may read Eq. 15 of a set that reads quantities itself (C3 of C3's inputs):
    each is built after what it reads, and the nested quantities are computed first."""
    doc = assembly_doc("C3")
    doc["quantities"]["t_C3"] = {"expected_time_per_unit": "C3"}
    doc["metric_sets"] = {"C4": {"terms": [{"metrics": ["time_to_completion"], "rule": {"default": 1, "cases": [
        {"value": -1, "when": [{"left": "quantity(t_C3)", "op": ">", "right": 45}, {"left": "G(self)", "op": ">", "right": 0},
                               {"left": "a(self)", "op": "==", "right": "g"}, {"left": "a(other)", "op": "==", "right": "g"}]}]}}]},
                          **doc["metric_sets"]}
    doc["scenario"]["metrics"] = "C4"
    s = parse_scenario(doc, "nested.toml")
    (t_c3,) = s.metric_set("C4").quantities
    assert t_c3.metrics is s.metric_set("C3")
    # C3 waits after a good human action: t_C3 = t_C2 of Eq. 15 (42.2222 > 45 is false)
    assert s.quantities("C4") == {"t_C3": 42.2222}
    assert s.decide({"human": "g"}).profile["robot"] == "g"


# -- the task protocol ---------------------------------------------------------------------------
def test_a_task_table_is_a_task_of_the_core_protocol():
    s = load_scenario("assembly_c1").with_units(3)
    task = s.task
    assert isinstance(task, ScenarioTask) and isinstance(task, Task)
    start = task.initial_state()
    assert isinstance(start, State) and start.task is task and hash(start) == hash(task.state(0))
    assert task.metric_sets is s.metric_sets and set(task.behaviour) == {"human"}
    wrong = start.apply(0, "b")
    assert wrong == task.state(0, ["wrong_cube"]) and wrong.legal_actions(1) == ("c",)  # immediate correction
    assert wrong.apply(1, "c") == start
    assert start.apply(1, "c") == start  # nothing to remove: units done stay >= 0
    assert not task.state(1).apply(0, "g").complete and task.state(1).apply(0, "g").apply(1, "g").complete
    assert task.state(2).apply(0, "g").complete  # the human placed the last cube
    assert not task.state(3, ["wrong_cube"]).complete
    with pytest.raises(InvalidGameError, match="done must be an integer in 0..3"):
        task.state(4)
    with pytest.raises(InvalidGameError, match="unknown flag 'tool'"):
        task.state(0, ["tool"])


def test_the_turn_loop_plays_the_file_as_the_builtin_plays_the_puzzle():
    """Table 3, scenario b, g, g of puzzle two (t_h = 20, t_r = 60, Nao's pass 20 s): 160 s under
    C1 (2 iterations, the last ended by the human) and 140 s under C2."""
    for case, seconds, iterations in (("C1", 160.0, 2), ("C2", 140.0, 3)):
        s = load_scenario(f"assembly_{case.lower()}").with_parameters(units=2, durations={"robot": {"w": 20}})
        played = play_task(s.task, by_agent({"human": replay({"human": "bgg"}), "robot": s.robot()}))
        assert played.time == seconds and len(played.record.iterations) == iterations


def test_turn_and_iteration_of_a_state():
    s = load_scenario("assembly_c2")
    turn = Turn.begin(s.task.state(1))
    assert turn.iteration.state == s.task.state(1) and turn.iteration == s.task.initial_state().iteration()
    assert turn.play("g").legal_actions() == ("g", "w", "c")
    assert turn.play("b").legal_actions() == ("c",)


def test_a_decision_is_made_over_the_legal_actions_only():
    """With immediate corrections in the file's legality a wrong cube leaves the robot c alone:
    a metric set that penalises c (its d_{M,S} over every action would answer b with w, worth 0)
    plays c, the only legal action, and its robot plays the whole task (before, the tree was
    solved over every action and the robot refused)."""
    doc = assembly_doc("C1")
    doc["metric_sets"]["C1"]["terms"] = [{"metrics": ["time_to_completion"], "rule": {"default": 1, "cases": [
        {"value": -1, "when": [{"left": "a(self)", "op": "==", "right": "c"}]}]}}]
    s = parse_scenario(doc, "odd.toml")
    assert s.decide({"human": "b"}).profile["robot"] == "c"
    d = s.robot().decision_after(s.initial_state(), {"human": "b"})
    assert d.action == "c" and d.utilities["w"] == 0.0 > d.utilities["c"] and d.alternatives == ("c",)
    # g after g and w (U > 0), c after b: C1's reactions (Sec. 5.2), so C1's exact time
    assert s.evaluate()["C1"].mean == load_scenario("assembly_c1").evaluate()["C1"].mean


def test_with_parameters_validates_again():
    s = load_scenario("assembly_c3")
    assert s.with_units(2).task.units == 2 and s.task.units == 4
    assert s.with_durations({"robot": {"g": 45}}).agents[1].action("g").duration == 45.0
    with pytest.raises(ScenarioError, match=r"assembly_c3: agents\[1\].actions\[0\].duration: expected a number >= 0"):
        s.with_durations({"robot": {"g": -1}})
    with pytest.raises(ScenarioError, match=r"assembly_c3: durations.robot: expected an action of 'robot' \(g, w, c\), got 'x'"):
        s.with_durations({"robot": {"x": 3}})
    with pytest.raises(ScenarioError, match=r"assembly_c3: behaviour.human: expected probabilities that sum to 1"):
        s.with_behaviour("human", {"g": 0.5})
    with pytest.raises(ScenarioError, match=r"assembly_c3: task.units: expected an integer in 1..1000000"):
        s.with_units(0)
    one = load_scenario("weights_example")
    with pytest.raises(ScenarioError, match=r"task.units: expected a \[task\] table"):
        one.with_units(2)
    with pytest.raises(ScenarioError, match=r"weights_example: task: expected a \[task\] table"):
        one.task  # noqa: B018


def test_state_dependent_progress_changes_the_iteration():
    """A progress case that reads the state: the robot placing the last cube is a regression
    (G = -1: the last cube is the human's to place) and C1's robot waits then. The iteration of each state is its own (the constraint
    is bound to the state); without such a case all states share one."""
    doc = assembly_doc("C1")
    doc["agents"][1]["actions"][0]["progress_cases"].append({"value": -1, "when": [{"left": "remaining", "op": "==", "right": 1}]})
    s = parse_scenario(doc, "late.toml").with_units(3)
    task = s.task
    assert task.state(0).iteration() != task.state(2).iteration()
    plain = load_scenario("assembly_c1").task
    assert plain.state(0).iteration() == plain.state(2).iteration()
    slots = s.policy()
    table = task.table
    chosen = {(table.turns[n].start.done, table.turns[n].actions): table.legal[n][slots[n]] for n in table.decisions}
    assert chosen[(2, ("w",))] == "w" and chosen[(1, ("w",))] == "g"


def test_every_action_and_state_of_the_files_task_is_the_builtin_board():
    """The file's dynamics equal the Board's (the puzzle's, written once in tasks.assembly) in
    every state and for every action, deferred corrections included."""
    for correction in ("immediate", "deferred"):
        doc = assembly_doc("C1")
        if correction == "deferred":
            del doc["task"]["legal"]
        s = parse_scenario(doc, "c1.toml").with_units(3)
        builtin = AssemblyTask(Durations((20, 0, 20), (60, 0, 60)), 3, correction)
        for placed, wrong in itertools.product(range(4), (False, True)):
            if placed == 3 and wrong:
                continue
            board = builtin.board(placed, wrong)
            state = s.task.state(placed, ["wrong_cube"] if wrong else [])
            assert state.complete == board.complete
            for agent in range(2):
                assert state.legal_actions(agent) == board.legal_actions(agent)
                for action in s.agents[agent].action_names:
                    after = board.apply(agent, action)
                    assert state.apply(agent, action) == s.task.state(after.placed, ["wrong_cube"] if after.wrong else [])

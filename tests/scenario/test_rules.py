"""The interpreter of the data-driven rules: terms, conditions, the first case that holds, ``other``
as Eq. 13's i', partial profiles, state terms, effects and state tests; a comparison table equals
the catalogue's Python rule (Eq. 13)."""

from __future__ import annotations

import itertools

import pytest

from hrcopt.core import Action, ActionProfile, Agent, Iteration, UtilityFunction
from hrcopt.metrics import FasterAgentYields
from hrcopt.scenario import load_scenario, parse_scenario
from hrcopt.scenario.rules import (
    ActionEffect,
    Case,
    ComparisonRule,
    Condition,
    Effect,
    Situation,
    StateTest,
    TableConstraint,
    Term,
    first_case,
    holds,
    term_value,
)
from tests.scenario.helpers import assembly_doc

HUMAN = Agent("human", "human", (Action("g", 20, units=1), Action("w", 0), Action("b", 20)))
ROBOT = Agent("robot", "robot", (Action("g", 60, units=1), Action("w", 0), Action("c", 60)))
AGENTS = (HUMAN, ROBOT)


def number(x: float) -> Term:
    return Term("number", value=x)


def literal(x: str) -> Term:
    return Term("literal", value=x)


class FakeState:
    def __init__(self, done: int, units: int, flags: set[str]) -> None:
        self.done, self.remaining, self._flags = done, units - done, flags

    def flag(self, name: str) -> bool:
        return name in self._flags


def test_terms_read_the_profile_the_durations_units_and_state():
    profile = ActionProfile(("human", "robot"), ("b", "g"))
    at = Situation(AGENTS, profile, agent=1, progress=(-1.0, -1.0), state=FakeState(1, 4, {"wrong"}))
    assert term_value(Term("a", "previous"), at) == "b"
    assert term_value(Term("a", "self"), at) == "g"
    assert term_value(Term("t", "self"), at) == 60.0
    assert term_value(Term("t", "human"), at) == 20.0
    assert term_value(Term("units", "self"), at) == 1.0
    assert term_value(Term("G", "previous"), at) == -1.0
    assert term_value(Term("done"), at) == 1.0
    assert term_value(Term("remaining"), at) == 3.0
    assert term_value(Term("flag", "wrong"), at) == 1.0
    assert term_value(Term("flag", "tool"), at) == 0.0


def test_a_condition_on_an_agent_that_has_not_acted_does_not_hold():
    """The iteration ends when the human completes the task: the robot's terms are missing."""
    partial = ActionProfile(("human",), ("g",))
    at = Situation(AGENTS, partial, agent=0)
    assert not holds((Condition(Term("a", "next"), "==", literal("g")),), at)
    assert not holds((Condition(Term("a", "robot"), "!=", literal("g")),), at)
    assert holds((Condition(Term("a", "self"), "==", literal("g")),), at)


@pytest.mark.parametrize("op, left, right, expected", [
    ("<", 1, 2, True), ("<=", 2, 2, True), (">", 2, 2, False), (">=", 3, 2, True), ("==", 2, 2, True), ("!=", 2, 2, False),
])
def test_operators(op, left, right, expected):
    assert holds((Condition(number(left), op, Term("done")),), Situation((), state=FakeState(right, 9, set()))) is expected


def test_first_case_wins_and_other_is_some_other_agent():
    """Eq. 13's i': the case holds when one other agent makes all its conditions hold."""
    three = (HUMAN, Agent("human2", "human", HUMAN.actions), ROBOT)
    cases = (Case(-1.0, (Condition(Term("a", "other"), "==", literal("g")), Condition(Term("t", "other"), "<", Term("t", "self")))),
             Case(5.0, ()))
    profile = ActionProfile(("human", "human2", "robot"), ("w", "g", "g"))
    assert first_case(cases, 1.0, Situation(three, profile, agent=2)) == -1.0  # human2 did g faster
    profile = ActionProfile(("human", "human2", "robot"), ("g", "w", "g"))
    assert first_case(cases, 1.0, Situation(three, profile, agent=2)) == -1.0  # human did
    profile = ActionProfile(("human", "human2", "robot"), ("w", "w", "g"))
    assert first_case(cases, 1.0, Situation(three, profile, agent=2)) == 5.0  # nobody: the next case
    assert first_case((), 1.0, Situation(three, profile, agent=2)) == 1.0  # the default


def test_comparison_table_is_eq13_of_the_catalogue():
    """The file's comparison table of Eq. 13 and the catalogue's FasterAgentYields give the same
    reward for every profile and agent, over durations that make either agent the faster one."""
    doc = assembly_doc("C2")
    for t_h, t_r in ((20, 60), (60, 20), (30, 30)):
        doc["agents"][0]["actions"][0]["duration"] = doc["agents"][0]["actions"][2]["duration"] = t_h
        doc["agents"][1]["actions"][0]["duration"] = doc["agents"][1]["actions"][2]["duration"] = t_r
        s = parse_scenario(doc, "c2.toml")
        it = s.iteration(behaviour=False)
        table = s.metric_set().terms[0].rule
        assert isinstance(table, ComparisonRule)
        for actions in itertools.product("gwb", "gwc"):
            profile = it.profile(actions)
            progress = tuple(it.constraint.task_progress(profile, i) for i in range(2))
            for i in range(2):
                assert table.reward(profile, i, progress, it) == FasterAgentYields().reward(profile, i, progress, it)


def test_catalogue_rule_equals_comparison_table_in_the_file():
    doc = assembly_doc("C2")
    named = assembly_doc("C2")
    named["metric_sets"]["C2"]["terms"][0]["rule"] = "faster-agent-yields"
    a, b = parse_scenario(doc, "table"), parse_scenario(named, "named")
    f_u = UtilityFunction()
    for actions in itertools.product("gwb", "gwc"):
        assert f_u.action_utilities(a.iteration(), a.metric_set(), actions) == \
            f_u.action_utilities(b.iteration(), b.metric_set(), actions)


def test_rule_lists_its_actions_and_quantities():
    s = load_scenario("assembly_c3")
    rule = s.metric_set("C3").terms[0].rule
    assert rule.quantity_names == ("t_C2", "t_C1")
    assert [q.name for q in rule.quantities] == ["t_C2", "t_C1"]
    assert ComparisonRule((Case(1.0, (Condition(Term("a", "previous"), "==", literal("b")),)),)).action_names == ("b",)


def test_effects_and_state_tests():
    flag = Condition(Term("flag", "wrong"), "==", number(1))
    fix = ActionEffect(Effect(done=-1), (Case(Effect(clear=frozenset({"wrong"})), (flag,)),))
    assert fix.effect(FakeState(2, 4, {"wrong"})) == Effect(clear=frozenset({"wrong"}))
    assert fix.effect(FakeState(2, 4, set())) == Effect(done=-1)
    assert Effect(done=-1).apply(0, frozenset(), 4) == (0, frozenset())  # units done stay within 0..units
    assert Effect(done=2, set=frozenset({"x"})).apply(3, frozenset({"y"}), 4) == (4, frozenset({"x", "y"}))
    only_when_clean = StateTest((Condition(Term("flag", "wrong"), "==", number(0)),))
    assert only_when_clean(FakeState(0, 4, set())) and not only_when_clean(FakeState(0, 4, {"wrong"}))
    assert StateTest(())(FakeState(0, 4, {"wrong"}))


def test_a_constraint_that_reads_no_state_is_the_same_in_every_state():
    """Then the iterations of all states are equal (Sec. 5.1.2) and a robot decides once per
    human action; one that reads the state is bound to it."""
    progress = {(a.name, x): 0.0 for a in AGENTS for x in a.action_names}
    plain = TableConstraint(AGENTS, progress)
    assert plain.bound(FakeState(1, 4, set())) is plain
    late = TableConstraint(AGENTS, progress, {("human", "g"): (Case(1.0, (Condition(Term("done"), ">=", number(2)),)),)})
    s1, s2 = FakeState(1, 4, set()), FakeState(2, 4, set())
    assert late.bound(s1) == late.bound(s1) and late.bound(s1) != late.bound(s2)
    profile = ActionProfile(("human", "robot"), ("g", "w"))
    assert late.bound(s1).task_progress(profile, 0) == 0.0 and late.bound(s2).task_progress(profile, 0) == 1.0
    it = Iteration(AGENTS, late.bound(s2), 80.0)
    assert it.constraint.task_progress(profile, 0) == 1.0

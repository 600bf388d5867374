"""The one registry type: a new name is added, a taken one needs replace=True, a missing one is
an error listing the names known; every registry of the library follows that rule."""

from __future__ import annotations

import pytest

from hrcopt.core import MetricSet, Registry
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.methods import METHODS, ExtensiveForm, get_method, register_method
from hrcopt.metrics import (
    C1,
    CATALOGUE,
    METRIC_SETS,
    REWARD_RULES,
    Metric,
    RuleSpec,
    get_metric_set,
    register_metric,
    register_metric_set,
    register_reward_rule,
)
from hrcopt.strategies import STRATEGIES, PureNash, register_strategy
from hrcopt.tasks import TASKS, register_task


def test_a_new_name_is_added_and_a_taken_one_is_refused_naming_both():
    reg: Registry[MetricSet] = Registry("metric set", MetricSet, {"A": MetricSet("A", ())})
    b = reg.register(MetricSet("B", ()))
    assert list(reg) == ["A", "B"] and reg["B"] is b and len(reg) == 2
    with pytest.raises(InvalidGameError, match=r"a metric set named 'A' is already registered \(registered: A, B\); "
                                               r"pass replace=True"):
        reg.register(MetricSet("A", ()))
    assert reg.register(b) is b  # the very object again: nothing changes


def test_replace_puts_the_new_object_in_the_old_ones_place():
    reg: Registry[MetricSet] = Registry("metric set", MetricSet)
    old = reg.register(MetricSet("A", ()))
    new = reg.register(MetricSet("A", (), "another"), replace=True)
    assert reg["A"] is new and reg["A"] is not old and list(reg) == ["A"]


def test_a_missing_name_lists_the_known_ones_and_membership_never_raises():
    reg: Registry = Registry("task", entries={"b": dict, "a": list})
    with pytest.raises(UnknownNameError, match=r"unknown task 'c'; expected one of a, b"):
        reg["c"]
    assert "c" not in reg and ["x"] not in reg and reg.get("c") is None and reg.get("a") is list
    assert reg.unregister("a") is list and list(reg) == ["b"]
    with pytest.raises(UnknownNameError, match="unknown task 'a'"):
        reg.unregister("a")


def test_objects_of_the_wrong_kind_and_bad_names_are_refused():
    with pytest.raises(InvalidGameError, match="a metric set must be a MetricSet, got str"):
        Registry("metric set", MetricSet).register("C9")
    with pytest.raises(InvalidGameError, match="a task factory must be callable, got int"):
        Registry("task").register(3, "three")
    with pytest.raises(InvalidGameError, match="a task name must be a non-empty string, got ''"):
        Registry("task").register(dict, "")


def test_every_registry_of_the_library_is_one_registry_with_the_one_rule():
    for reg in (TASKS, METRIC_SETS, METHODS, STRATEGIES, CATALOGUE, REWARD_RULES):
        assert isinstance(reg, Registry)
    assert {"constant", "faster-agent-yields", "expected-time", "posture-comfort"} <= set(REWARD_RULES)
    calls = [
        lambda replace: register_task("assembly", dict, replace=replace),
        lambda replace: register_metric_set(MetricSet("C1", ()), replace=replace),
        lambda replace: register_method("pief", dict, replace=replace),
        lambda replace: register_strategy("nash", dict, replace=replace),
        lambda replace: register_metric(Metric("time_to_completion", "T", ("common",), "d"), replace=replace),
        lambda replace: register_reward_rule(RuleSpec("constant", dict, {}, "d"), replace=replace),
    ]
    for call in calls:
        with pytest.raises(InvalidGameError, match="already registered"):
            call(False)
    assert get_metric_set("C1") is C1 and isinstance(get_method("pief"), ExtensiveForm) and STRATEGIES["nash"] is PureNash


def test_re_registering_a_metric_set_gives_the_new_object_to_whoever_names_it():
    first = register_metric_set(MetricSet("mine", (), "first"))
    try:
        second = register_metric_set(MetricSet("mine", (), "second"), replace=True)
        assert get_metric_set("mine") is second and second is not first
    finally:
        METRIC_SETS.unregister("mine")


def test_contents_is_a_value_that_changes_with_every_registration():
    reg: Registry[MetricSet] = Registry("metric set", MetricSet, {"A": MetricSet("A", ())})
    before = reg.contents
    assert reg.contents is before and {before: 1}[reg.contents] == 1  # unchanged: the same key
    reg.register(reg["A"], "A")  # the object already held: nothing changes
    assert reg.contents == before
    reg.register(MetricSet("A", ()), replace=True)  # an equal-looking set, another object
    replaced = reg.contents
    assert replaced != before
    reg.register(MetricSet("B", ()))
    reg.unregister("B")
    assert reg.contents == replaced and reg.contents is not replaced

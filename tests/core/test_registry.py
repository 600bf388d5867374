"""The one registry type: a new name is added, a taken one needs replace=True, a missing one is
an error listing the names known; every registry of the library follows that rule. A built-in
entry named by where it lives is listed and held before its module is imported; the strategies'
and methods' tables name every class their modules define."""

from __future__ import annotations

import collections
import importlib
import pkgutil
import subprocess
import sys
from typing import Any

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


def test_a_lazy_entry_is_listed_known_and_held_before_its_module_is_imported(tmp_path, monkeypatch):
    (tmp_path / "lazy_entry_probe.py").write_text("class Thing:\n    name = 'thing'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg: Registry = Registry("task", entries={"a": list}, lazy={"thing": "lazy_entry_probe:Thing"})
    assert list(reg) == ["a", "thing"] and "thing" in reg and len(reg) == 2 and reg.lazy() == {"thing": "lazy_entry_probe:Thing"}
    with pytest.raises(UnknownNameError, match=r"unknown task 'b'; expected one of a, thing"):
        reg["b"]
    assert "lazy_entry_probe" not in sys.modules
    with pytest.raises(InvalidGameError, match="a task named 'thing' is already registered"):
        reg.register(dict, "thing")  # the name is taken before its object is loaded
    thing = sys.modules["lazy_entry_probe"].Thing
    assert reg["thing"] is thing and reg.get("thing") is thing and reg.lazy() == {} and list(reg) == ["a", "thing"]
    assert reg.register(thing) is thing  # the very object again: nothing changes


def test_a_lazy_entry_at_no_module_attribute_or_a_taken_name_is_refused():
    for lazy in ({"x": "collections"}, {"x": ":OrderedDict"}, {"a": "collections:OrderedDict"}):
        with pytest.raises(InvalidGameError, match=r"a lazy task '(x|a)' must be a new name at 'module:attribute'"):
            Registry("task", entries={"a": list}, lazy=lazy)
    with pytest.raises(InvalidGameError, match="a task factory must be callable, got str"):
        Registry("task", lazy={"x": "string:ascii_letters"})["x"]


def test_contents_of_a_lazy_registry_holds_the_objects():
    reg: Registry = Registry("task", lazy={"od": "collections:OrderedDict"})
    before = reg.contents
    assert reg.lazy() == {} and before.key == (("od", collections.OrderedDict),)
    assert reg.contents is before  # the import changed nothing: the same key


def _declared(package: Any, method: str) -> dict[str, type]:
    """The classes the modules of ``package`` define with a ``name`` and the protocol's
    ``method`` (Strategy.solve, Method.build), by that name."""
    found: dict[str, type] = {}
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        for obj in vars(module).values():
            if (isinstance(obj, type) and obj.__module__ == module.__name__ and isinstance(obj.__dict__.get("name"), str)
                    and callable(getattr(obj, method, None))):
                assert obj.name not in found, f"two {package.__name__} classes named {obj.name!r}"
                found[obj.name] = obj
    return found


@pytest.mark.parametrize(("registry", "package", "method"), [(STRATEGIES, "hrcopt.strategies", "solve"),
                                                              (METHODS, "hrcopt.methods", "build")])
def test_the_lazy_tables_name_every_strategy_and_method_the_modules_define(registry, package, method):
    declared = _declared(importlib.import_module(package), method)
    assert set(declared) == set(registry) and {n: registry[n] for n in registry} == declared


def test_looking_up_one_strategy_and_method_loads_their_modules_only():
    probe = ("import sys; from hrcopt.strategies import STRATEGIES; from hrcopt.methods import METHODS\n"
             "assert list(STRATEGIES) == ['nash', 'spe', 'dominance', 'pareto', 'stackelberg', 'mixed-nash']\n"
             "assert 'bellman' in METHODS and len(METHODS) == 3\n"
             "STRATEGIES['spe'](); METHODS['pief']()\n"
             "print(sorted(m for m in sys.modules if m.startswith(('hrcopt.strategies.', 'hrcopt.methods.'))))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["['hrcopt.methods.extensive',", "'hrcopt.methods.normal_form',", "'hrcopt.strategies.base',",
                                  "'hrcopt.strategies.nash']"]

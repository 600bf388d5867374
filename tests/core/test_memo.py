"""The caches' rules: bounded, keyed by values they hold (snapshots of anything else), all
emptied by one call."""

from __future__ import annotations

import copy
import functools
import importlib
import pkgutil
import sys
from dataclasses import dataclass, field

import pytest

import hrcopt
from hrcopt import decision_function
from hrcopt.core import memo
from hrcopt.core.memo import BoundedCache, Held, Immutable, Singleton, clear_caches, is_value, snapshot, value_key
from hrcopt.humans import ActionDistribution
from hrcopt.metrics import C2, C3
from hrcopt.tasks.assembly.points import assembly_table, case_policy
from hrcopt.study.colours import relative_luminance
from hrcopt.study.decisions import decide as study_decide
from hrcopt.tasks import get_task
from hrcopt.tasks.assembly import Durations, HumanModel
from hrcopt.tasks.decisions import decide


def test_clear_caches_empties_every_cache_of_the_library():
    task = get_task("assembly")
    decide(task, C3, {"human": "g"}, {"human": ActionDistribution({"g": 0.7, "w": 0.2, "b": 0.1})})
    decide(task, C2, {"human": "b"})
    study_decide("C3", "g", i1=0.7, i2=0.2)
    case_policy("C2", 4, Durations(), None)
    assembly_table(3, Durations())
    relative_luminance("#336699")
    decide(task, C2, {"human": "g"}, {"human": HumanModel(0.7, 0.2)}, decision=decision_function("bellman", "spe"))
    caches = list(memo._CACHES)
    assert sum(len(c) for c in caches) > 0 and assembly_table.cache_info().currsize > 0
    clear_caches()
    assert [len(c) for c in caches] == [0] * len(caches)
    assert assembly_table.cache_info().currsize == relative_luminance.cache_info().currsize == 0
    # and everything is computed again, to the same answers
    assert decide(task, C2, {"human": "b"}).action == "c"


def library_caches() -> tuple[list[tuple[str, BoundedCache]], list[tuple[str, functools._lru_cache_wrapper]]]:
    """Every module-level cache of the library, every module imported: its bounded caches and
    its functions memoised by ``functools.lru_cache`` / ``functools.cache``."""
    for info in pkgutil.walk_packages(hrcopt.__path__, "hrcopt."):
        importlib.import_module(info.name)
    bounded, memoised = {}, {}
    for name, module in list(sys.modules.items()):
        if name == "hrcopt" or name.startswith("hrcopt."):
            for attribute, value in vars(module).items():
                if isinstance(value, BoundedCache):
                    bounded[id(value)] = (f"{name}.{attribute}", value)
                elif isinstance(value, functools._lru_cache_wrapper) and value.__module__ == name:
                    memoised[id(value)] = (f"{name}.{attribute}", value)
    return list(bounded.values()), list(memoised.values())


@pytest.mark.slow
def test_clear_caches_reaches_every_module_level_cache_of_every_module():
    bounded, memoised = library_caches()
    names = {name.rsplit(".", 1)[1] for name, _ in bounded}
    assert {"_PROFILES", "_SHAPES", "_PUZZLES", "_DECISIONS"} <= names  # the ones a benchmark left warm, and the study's
    unregistered = [name for name, f in memoised if not any(clear == f.cache_clear for clear in memo._CLEARERS)]
    assert unregistered == [], f"lru caches that clear_caches does not empty: {unregistered}"
    for name, cache in bounded:
        cache.put(("sentinel", name), name)
    clear_caches()
    assert [name for name, cache in bounded if len(cache)] == []
    assert [name for name, f in memoised if f.cache_info().currsize] == []


def test_a_bounded_cache_drops_its_oldest_or_least_recently_used_entry():
    fifo, lru = BoundedCache(2), BoundedCache(2, lru=True)
    for cache in (fifo, lru):
        cache.put("a", 1)
        cache.put("b", 2)
        assert cache.get("a") == 1
        cache.put("c", 3)
    assert (fifo.get("a"), fifo.get("b")) == (None, 2)
    assert (lru.get("a"), lru.get("b")) == (1, None)
    with pytest.raises(ValueError, match="at least one entry"):
        BoundedCache(0)


@dataclass
class Plain:
    values: dict = field(default_factory=dict)


class Identity:
    pass


def test_values_key_by_themselves_and_anything_else_is_copied():
    model = HumanModel(0.6, 0.2)
    assert is_value(model) and snapshot(model) is model and snapshot(C2) is C2  # a MetricSet is immutable
    assert not is_value(Plain()) and not is_value(Identity())
    given = Plain({"a": 1})
    copied = snapshot(given)
    assert copied == given and copied is not given
    given.values["a"] = 2
    assert copied.values == {"a": 1}
    assert snapshot(Identity()) is not None and type(snapshot(Identity())) is Identity


def test_held_snapshots_are_equal_by_value():
    a, b, c = Held(Plain({"x": [1, 2]})), Held(Plain({"x": [1, 2]})), Held(Plain({"x": [1, 3]}))
    assert a == b and hash(a) == hash(b) and a != c
    assert value_key(Plain()) == Held(Plain()) and value_key(("a", 1)) == ("a", 1)
    assert {a: 1}[b] == 1


class Rule(Immutable):
    pass


class Method(Singleton):
    pass


def test_immutable_and_singleton_types_are_their_own_copies():
    rule = Rule()
    assert copy.copy(rule) is rule and copy.deepcopy(rule) is rule
    assert Method() is Method() and copy.deepcopy(Method()) is Method()

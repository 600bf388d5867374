"""f_u (Eq. 7, 12) and its caches: a table is the current object's, however the objects it was
computed from were reused, recreated or changed after use."""

from __future__ import annotations

import gc
from dataclasses import dataclass

import pytest

from hrcopt.core import Action, Agent, Iteration, MetricSet, UtilityFunction, WeightedReward
from hrcopt.core.profiles import ActionProfile
from hrcopt.metrics import PostureComfortReward
from hrcopt.metrics.catalogue import ComfortRange

ANGLES = ("-25", "0", "25")


@dataclass(frozen=True)
class Progress:
    """G = 1 for every action (a value: hashable, equal by its fields)."""

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return 1.0


def gutter_like(constraint=None) -> Iteration:  # noqa: ANN001
    human = Agent("human", "human", tuple(Action(a, 2.0 + k) for k, a in enumerate(ANGLES)))
    robot = Agent("robot", "robot", tuple(Action(a, 1.0 + k) for k, a in enumerate(ANGLES)))
    return Iteration((human, robot), constraint if constraint is not None else Progress(), 6.0)


def uncached(iteration: Iteration, metrics: MetricSet) -> list[tuple[float, ...]]:
    """Eq. 7 profile by profile (UtilityFunction.action_utilities reads no cache)."""
    f = UtilityFunction()
    return [f.action_utilities(iteration, metrics, (h, r)) for h in ANGLES for r in ANGLES]


def test_an_unhashable_rule_recreated_300_times_gives_every_table_right():
    # PostureComfortReward holds a dict of angles: it cannot be hashed. Each rule is dropped
    # after use, so a new one may get its address: a table must still be the new rule's.
    iteration = gutter_like()
    f = UtilityFunction()
    wrong = 0
    gc.freeze()  # what the suite made before: each collection below looks at this test's objects only
    try:
        for k in range(300):
            low = -20.0 + (k % 37)
            rule = PostureComfortReward({"-25": -25.0 + k % 11, "0": 0.0, "25": 25.0 - k % 7},
                                        ComfortRange(low, low + 10.0, low - 15.0, low + 25.0))
            metrics = MetricSet(f"posture-{k}", (WeightedReward(("posture",), rule),))
            wrong += list(f.utility_table(gutter_like(), metrics)) != uncached(iteration, metrics)
            del rule, metrics
            gc.collect()
    finally:
        gc.unfreeze()
    assert wrong == 0


def test_an_unhashable_rule_changed_after_use_gives_the_new_table_to_a_new_metric_set():
    rule = PostureComfortReward({"-25": -25.0, "0": 0.0, "25": 25.0})
    f = UtilityFunction()
    before = MetricSet("posture", (WeightedReward(("posture",), rule),))
    first = f.utility_table(gutter_like(), before)
    rule.angles["25"] = 0.0  # the user changes the rule they gave
    after = MetricSet("posture", (WeightedReward(("posture",), rule),))
    assert list(f.utility_table(gutter_like(), after)) == uncached(gutter_like(), after) != list(first)
    # the first set keeps the rule it was given
    assert f.utility_table(gutter_like(), before) == first
    assert list(first) == uncached(gutter_like(), before)


def test_equal_unhashable_rules_share_one_table():
    f = UtilityFunction()
    a = MetricSet("a", (WeightedReward(("posture",), PostureComfortReward({"25": 10.0})),))
    b = MetricSet("b", (WeightedReward(("posture",), PostureComfortReward({"25": 10.0})),))
    assert f.utility_table(gutter_like(), a) is f.utility_table(gutter_like(), b)


@dataclass
class Sign:
    """A user's constraint that can be changed (a plain dataclass: equal by value, unhashable)."""

    sign: float = 1.0

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return self.sign if agent == 1 else 1.0


def test_a_constraint_changed_after_use_gives_a_new_iteration_its_new_utilities():
    f = UtilityFunction()
    metrics = MetricSet("plain")
    constraint = Sign(1.0)
    old = gutter_like(constraint)
    assert f.utility_table(old, metrics)[0] == (3.0, 6.0)  # t / t_a * G: 6/2, 6/1
    constraint.sign = -1.0  # changed after use
    assert f.utility_table(gutter_like(constraint), metrics)[0] == (3.0, -6.0)
    assert f.utility_table(gutter_like(Sign(-1.0)), metrics)[0] == (3.0, -6.0)  # a new, equal one
    assert old.constraint.sign == 1.0 and f.utility_table(old, metrics)[0] == (3.0, 6.0)  # the old iteration keeps its own
    assert f.utility_profile(gutter_like(Sign(-1.0)), metrics)[("-25", "-25")] == (3.0, -6.0)


class Tilt:
    """A user's constraint with identity equality (no __eq__), changed after use."""

    def __init__(self, sign: float) -> None:
        self.sign = sign

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return self.sign


def test_an_identity_hashed_constraint_changed_after_use_gives_the_new_utilities():
    f = UtilityFunction()
    metrics = MetricSet("plain")
    constraint = Tilt(1.0)
    assert f.utility_table(gutter_like(constraint), metrics)[0] == (3.0, 6.0)
    constraint.sign = -1.0
    assert f.utility_table(gutter_like(constraint), metrics)[0] == (-3.0, -6.0)


@pytest.mark.parametrize("value", [Progress(), Sign(1.0), Tilt(1.0)])
def test_an_iteration_holds_a_snapshot_of_a_constraint_that_is_not_a_value(value):
    iteration = gutter_like(value)
    if isinstance(value, Progress):
        assert iteration.constraint is value  # a value stands for itself
    else:
        assert iteration.constraint is not value and type(iteration.constraint) is type(value)


def _signed(table) -> list:  # noqa: ANN001
    """The table's numbers as their repr (0.0 and -0.0 apart)."""
    return [[repr(u) for u in row] for row in table]


@pytest.mark.parametrize("case", ["C1", "C2", "C3-like weighted", "form"])
def test_the_plain_python_table_is_the_array_table_bit_for_bit(case, monkeypatch):
    # Eq. 7 over a small table is computed profile by profile in Python, over a large one rule by
    # rule over arrays: forcing either on the same iterations gives the same numbers, zeros' signs
    # included (the assembly task's 9 profiles and the team task's 27, new durations each).
    import numpy as np

    from hrcopt.core import utility
    from hrcopt.metrics import C1, C2
    from hrcopt.metrics.rules import ConstantReward, FasterAgentYields
    from hrcopt.tasks.assembly import AssemblyTask, Durations
    from hrcopt.tasks.assembly.task import AssemblyTeamTask

    metrics = {"C1": C1, "C2": C2,
               "C3-like weighted": MetricSet("w", (WeightedReward(("time",), FasterAgentYields(), 0.3),
                                                   WeightedReward(("errors",), ConstantReward(-0.5), 0.7))),
               "form": C2}[case]
    form = UtilityFunction(lambda d, g, r, t: g * r - d / t) if case == "form" else UtilityFunction()
    rng = np.random.default_rng(5)
    for _ in range(30):
        th, tr = (round(float(x), 6) for x in rng.uniform(1, 60, size=2))
        for task in (AssemblyTask(Durations((th, 0, th), (tr, 0, tr))),
                     AssemblyTeamTask(Durations((th, 0, th), (tr, 3, tr)), human_durations=((th, 0, th), (tr / 2, 0, tr / 2)))):
            it = task.iteration()
            rules = metrics.rules_in(it)
            table = utility.ProfileTable.of(it)
            plain = form._checked_table(it, metrics, rules)
            monkeypatch.setattr(utility, "PLAIN_PYTHON_PROFILES", 0)
            arrays = form._checked_table(it, metrics, rules)
            monkeypatch.undo()
            assert len(plain) == len(table.profiles) and _signed(plain) == _signed(arrays)
            assert list(plain) == uncached_profiles(it, metrics, form)


@dataclass(frozen=True)
class ByActionIndex:
    """R = 1 + the agent's position + the index of its action (asked profile by profile)."""

    quantities = ()

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return 1.0 + agent + int(profile.actions[agent][1:])


@dataclass(frozen=True)
class VectorisedByActionIndex(ByActionIndex):
    """The same R, also for every profile at once (``rewards``)."""

    def rewards(self, table, durations, iteration):  # noqa: ANN001, ANN201
        import numpy as np

        return np.array([[self.reward(p, i, g, iteration) for i in range(len(g))] for p, g in zip(table.profiles, table.progress)])


@pytest.mark.parametrize("rule", [ByActionIndex(), VectorisedByActionIndex()])
def test_a_large_table_takes_the_arrays_only_when_every_rule_gives_its_rewards(rule, monkeypatch):
    # 5 x 5 x 5 = 125 profiles, above PLAIN_PYTHON_PROFILES: a rule asked profile by profile is
    # asked within rows (the arrays would only convert its numbers); a rule with rewards is asked
    # once, over arrays. The numbers are Eq. 12's either way, to the last bit.
    from hrcopt.core import utility

    agents = tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{j}", 1.0 + i + j) for j in range(5))) for i in range(3))
    iteration = Iteration(agents, Progress(), 6.0)
    metrics = MetricSet("sequence", (WeightedReward(("time",), rule),))
    taken = []
    for name in ("rows", "_array_table"):
        method = getattr(utility.UtilityFunction, name)
        monkeypatch.setattr(utility.UtilityFunction, name,
                            lambda self, *args, _m=method, _n=name: (taken.append(_n), _m(self, *args))[1])
    table = UtilityFunction()._checked_table(iteration, metrics, metrics.rules_in(iteration))
    monkeypatch.undo()
    assert len(table) == 125 > utility.PLAIN_PYTHON_PROFILES
    assert taken == (["_array_table"] if isinstance(rule, VectorisedByActionIndex) else ["rows"])
    assert _signed(table) == _signed(uncached_profiles(iteration, metrics, UtilityFunction()))
    assert table[-1] == (6.0, 6.0, 6.0)  # (x4, x4, x4): U = G R t / t_a = 1 * (5 + i) * 6 / (5 + i)


def uncached_profiles(iteration: Iteration, metrics: MetricSet, form: UtilityFunction) -> list[tuple[float, ...]]:
    import itertools

    return [form.action_utilities(iteration, metrics, p) for p in itertools.product(*(a.action_names for a in iteration.agents))]


@pytest.mark.parametrize("th, tr", [(20.0, 60.0), (60.0, 20.0), (7.25, 7.25), (0.001, 999999.0)])
def test_eq_7_compiled_is_eq_7_rule_by_rule(th, tr):
    """UtilityFunction.compiled_rows (the rules' duration_rewards) gives the numbers rows gives,
    to the last bit, for no rule (C1: R = 1), one (C2: Eq. 13) and two weighted terms, over the
    whole table and a subgame's block of profiles; None for another form."""
    from hrcopt.core.utility import ProfileTable
    from hrcopt.metrics import C1, C2
    from hrcopt.metrics.rules import ConstantReward, FasterAgentYields
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    iteration = AssemblyTask(Durations((th, 0, th), (tr, 0, tr))).iteration()
    table = ProfileTable.of(iteration)
    f = UtilityFunction()
    flat = [t for agent in iteration.agents for t in agent.durations]
    two = MetricSet("two", (WeightedReward(("time",), FasterAgentYields(), 0.3), WeightedReward(("other",), ConstantReward(2.0), 0.5)))
    for metrics in (C1, C2, two):
        rules = metrics.rules_in(iteration)
        for profiles in (range(9), range(3, 6)):
            assert f.compiled_rows(table, rules, profiles)(iteration) == f.rows(iteration, rules, table, flat, profiles)
    assert UtilityFunction(lambda duration, progress, reward, t: reward).compiled_rows(table, (), range(9)) is None

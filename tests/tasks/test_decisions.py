"""The framework's robot for any task (:mod:`hrcopt.tasks.decisions`): ``decide`` reads the
utility of each of the robot's actions from the utility table when its action ends the
iteration; that is the solution of the one-leaf subgame, whatever the strategy (Eq. 6, 7)."""

from __future__ import annotations

import itertools

import pytest

from hrcopt import decision_function
from hrcopt.core.memo import clear_caches
from hrcopt.humans import ActionDistribution
from hrcopt.tasks.assembly import HumanModel
from hrcopt.metrics.sets import get_metric_set
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations
from hrcopt.tasks.decisions import _ROBOTS, FrameworkRobot, decide

DECISIONS = [decision_function("pief", "spe"), decision_function("pief", "pareto"), decision_function("normal-form", "nash")]


def _solved_per_action(task, metrics, given, humans, decision):
    """The reference: the decision's solution after the given actions and each robot action."""
    robot = FrameworkRobot(metrics, decision, humans)
    start = task.initial_state()
    iteration = robot.iteration(start)
    k = len(given)
    return {a: float(robot.solution_in(iteration, {**given, "robot": a}, start).utilities[k])
            for a in iteration.agents[k].action_names}


@pytest.mark.parametrize("decision", DECISIONS, ids=lambda d: f"{d.method.name}-{d.strategy.name}")
@pytest.mark.parametrize("case", ["C1", "C2", "C3"])
def test_utilities_of_the_robots_actions_are_the_solved_subgames(decision, case):
    task = AssemblyTask(Durations.from_ratio(3))
    metrics = get_metric_set(case, task)
    for (i1, i2), h in itertools.product([(0.6, 0.2), (0.1, 0.8), (0.3, 0.3)], "gwb"):
        humans = {"human": HumanModel(i1, i2)}
        got = decide(task, metrics, {"human": h}, humans, decision=decision)
        assert got.utilities == _solved_per_action(task, metrics, {"human": h}, humans, decision)
        assert got.action in got.alternatives


def test_a_team_and_figure_4_give_the_tables_utilities():
    """Two humans before the robot: the profile's row in product order. Figure 4 (t_h = 20 s,
    t_r = 60 s): after g the robot's utilities are +-1.33 (Eq. 12: 4 / 3 for g, 0 for w, -4 / 3
    for c under C1; under C2, Eq. 13 turns g's reward to -1 and w wins)."""
    team = AssemblyTeamTask()
    metrics = get_metric_set("C2", team)
    humans = {"human1": ActionDistribution({"g": 0.5, "w": 0.3, "b": 0.2}),
              "human2": ActionDistribution({"g": 0.2, "w": 0.6, "b": 0.2})}
    for h1, h2 in itertools.product("gw", repeat=2):  # after a b only c is legal
        given = {"human1": h1, "human2": h2}
        assert decide(team, metrics, given, humans).utilities == _solved_per_action(team, metrics, given, humans,
                                                                                     DECISIONS[0])
    figure4 = AssemblyTask(Durations(human=(20, 0, 20), robot=(60, 0, 60)))
    c1 = decide(figure4, get_metric_set("C1", figure4), {"human": "g"})
    c2 = decide(figure4, get_metric_set("C2", figure4), {"human": "g"})
    assert c1.action == "g" and c1.utilities == pytest.approx({"g": 4 / 3, "w": 0.0, "c": -4 / 3})
    assert c2.action == "w" and c2.utilities == pytest.approx({"g": -4 / 3, "w": 0.0, "c": -4 / 3})


def test_a_method_that_plans_ahead_solves_each_action():
    task = AssemblyTask(Durations.from_ratio(2), cubes=2)
    bellman = decision_function("bellman", "spe")
    metrics = get_metric_set("C2", task)
    humans = {"human": HumanModel(0.5, 0.3)}
    got = decide(task, metrics, {"human": "g"}, humans, decision=bellman)
    assert got.utilities == _solved_per_action(task, metrics, {"human": "g"}, humans, bellman)


def test_a_decision_for_a_new_human_model_leaves_no_reference_cycle():
    """What a decision derives (iterations, trees, the robot) is freed by reference counting
    once the caches drop it: a service deciding for ever new human models leaves no garbage
    that only Python's cyclic collector could free (each collection stops the server). The
    garbage counted is the library's: threads other tests left running (servers, schedulers)
    may make garbage of their own meanwhile."""
    import gc

    task = AssemblyTask(Durations((20, 0, 20), (60, 20, 60)))
    c3 = get_metric_set("C3", task)
    clear_caches()  # only this test's objects in the caches
    decide(task, c3, {"human": "g"}, {"human": ActionDistribution({"g": 0.5, "w": 0.25, "b": 0.25})})  # warm: tables, trees
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        for n in range(300):
            g = 0.2 + n / 1000
            decide(task, c3, {"human": "gwb"[n % 3]}, {"human": ActionDistribution({"g": g, "w": 0.1, "b": round(0.9 - g, 6)})})
        _ROBOTS.clear()  # as when they are dropped for newer ones
        gc.collect()
        ours = sorted({type(o).__qualname__ for o in gc.garbage if type(o).__module__.startswith("hrcopt")})
        assert ours == []
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        if enabled:
            gc.enable()


class Changing:
    """A user's human model that can be changed after use (hashed by identity)."""

    def __init__(self, probabilities: dict) -> None:
        self.probabilities = probabilities

    def action_probabilities(self, state, agent):  # noqa: ANN001, ANN201
        return self.probabilities


def test_a_human_model_changed_after_use_gives_the_new_models_decision():
    task = AssemblyTask(Durations((20, 0, 20), (60, 20, 60)))
    c3 = get_metric_set("C3")
    model = Changing({"g": 0.9, "w": 0.05, "b": 0.05})
    careful = decide(task, c3, {"human": "g"}, {"human": model})
    model.probabilities = {"g": 0.2, "w": 0.1, "b": 0.7}
    careless = decide(task, c3, {"human": "g"}, {"human": model})
    assert careless.quantities == decide(task, c3, {"human": "g"}, {"human": ActionDistribution(model.probabilities)}).quantities
    assert careful.quantities == decide(task, c3, {"human": "g"}, {"human": HumanModel(0.9, 0.05)}).quantities
    assert careful.quantities != careless.quantities
    robot = FrameworkRobot(c3, humans={"human": model})
    assert robot.humans["human"] is not model  # the robot's own copy


def test_robots_sharing_a_decision_report_their_own_quantities():
    # with a robot wait of 0 s, two reliable humans make Eq. 14 choose C2's table for both: the
    # decision is shared (one utility table), t_C1 and t_C2 (Eq. 15) are each robot's own
    task = AssemblyTask(Durations((20, 0, 20), (60, 0, 60)))
    c3 = get_metric_set("C3")
    a, b = HumanModel(0.9, 0.05), HumanModel(0.85, 0.1)
    da, db = decide(task, c3, {"human": "g"}, {"human": a}), decide(task, c3, {"human": "g"}, {"human": b})
    assert da.action == db.action == "w" and da.utilities == db.utilities
    assert da.quantities == FrameworkRobot(c3, humans={"human": a}).quantities(task.initial_state())
    assert db.quantities == FrameworkRobot(c3, humans={"human": b}).quantities(task.initial_state())
    assert da.quantities != db.quantities and db.quantities["t_C2"] < db.quantities["t_C1"]
    assert decide(task, c3, {"human": "g"}, {"human": HumanModel(0.2, 0.1)}).action == "g"  # an error-prone human: C1's


def test_decide_takes_a_metric_set_by_its_name_as_the_command_line_does():
    """``decide(task, "C2", ...)`` is the decision under the registered C2 (Figure 4: t_h = 20 s,
    t_r = 60 s; C2 waits after a good human action, C1 acts); a name no task or registry has is
    UnknownNameError listing the names."""
    from hrcopt.errors import InvalidGameError, UnknownNameError

    task = AssemblyTask(Durations(human=(20, 0, 20), robot=(60, 0, 60)))
    d = decision_function("pief", "spe")
    for name, robot in (("C1", "g"), ("C2", "w")):
        assert decide(task, name, {"human": "g"}).action == robot == decide(task, get_metric_set(name), {"human": "g"}).action
        assert d.decide(task.iteration(), get_metric_set(name), {"human": "g"}).profile["robot"] == robot
    with pytest.raises(UnknownNameError, match=r"unknown metric set 'C9'; expected one of .*C2"):
        decide(task, "C9", {"human": "g"})
    # the core's d_{M,S} knows no registry (the import contract): a name is one clear error, no AttributeError
    with pytest.raises(InvalidGameError, match=r"metrics must be a MetricSet, got 'C2'; .*hrcopt.metrics.get_metric_set\('C2'\)"):
        d.decide(task.iteration(), "C2", {"human": "g"})

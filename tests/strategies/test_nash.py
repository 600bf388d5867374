"""The subgame-perfect decision of a small iteration tree made from the iteration directly
(:func:`hrcopt.strategies.nash.small_tree_solution`, what d_{M,S} decides a new iteration by)
is the tree's backward induction (Sec. 4.2), plan order included, on random iterations."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt import decision_function
from hrcopt.core import Action, Agent
from hrcopt.core.iteration import Iteration
from hrcopt.core.utility import MetricSet, UtilityFunction, WeightedReward
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.methods import ExtensiveForm
from hrcopt.metrics import C2
from hrcopt.strategies import SubgamePerfect
from hrcopt.strategies.base import subgame_node
from hrcopt.strategies.nash import backward_induction, small_tree_solution
from hrcopt.tasks.assembly import AssemblyTask, Durations


class NoConstraint:
    def task_progress(self, profile, agent):
        return 0.0


class TableRule:
    """R of agent i in a profile, read from a table."""

    quantities = ()

    def __init__(self, table):
        self.table = table

    def reward(self, profile, agent, progress, iteration):
        return self.table[profile.actions][agent]


@st.composite
def small_iterations(draw):
    """2-4 agents of 2-4 actions (at most 64 profiles), some drawn by chance, utilities R
    (the form returns R) small integers (ties) or continuous."""
    n = draw(st.integers(2, 4))
    sizes = [draw(st.integers(2, 4 if n < 4 else 2)) for _ in range(n)]
    agents = tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{k}", 1.0) for k in range(m))) for i, m in enumerate(sizes))
    behaviour = {}
    for i, m in enumerate(sizes):
        if draw(st.booleans()) and draw(st.booleans()):
            weights = [draw(st.integers(0, 4)) for _ in range(m)]
            weights[0] += int(sum(weights) == 0)
            behaviour[f"a{i}"] = {f"x{k}": w / sum(weights) for k, w in enumerate(weights)}
    ties = draw(st.booleans())
    values = st.integers(-2, 2).map(float) if ties else st.floats(-10, 10, allow_nan=False, allow_subnormal=False)
    table = {p: tuple(draw(values) for _ in range(n)) for p in itertools.product(*(a.action_names for a in agents))}
    metrics = MetricSet("table", (WeightedReward(("table",), TableRule(table)),))
    return Iteration(agents, NoConstraint(), 1.0, behaviour=behaviour), metrics


def prefixes(iteration):
    """No action given, then the actions of the first j agents, every way."""
    sets = [a.action_names for a in iteration.agents]
    for j in range(len(sets) + 1):
        for combo in itertools.product(*sets[:j]):
            yield dict(zip(iteration.agent_names, combo))


@settings(max_examples=150, deadline=None)
@given(small_iterations())
def test_the_direct_solution_is_the_trees(case):
    iteration, metrics = case
    utility = UtilityFunction(lambda duration, progress, reward, t: reward)
    d = decision_function("pief", "spe", utility)
    for given_ in itertools.islice(prefixes(iteration), 60):
        game = ExtensiveForm().build(iteration, metrics, utility)
        tree = SubgamePerfect().solve(game, given_)
        direct = small_tree_solution(iteration, metrics, utility, given_)
        if direct is None:  # only a tie at the maximum in the subgame sends the decision to the tree
            node = subgame_node(game.arrays, given_)
            assert backward_induction(game.arrays, node)[2][node]
        else:
            assert direct == tree and list(direct.plan.items()) == list(tree.plan.items())
        assert d.decide(iteration, metrics, given_) == tree


def test_figure_4_new_durations_decide_as_the_tree():
    utility = UtilityFunction()
    for th, tr in ((20.0, 60.0), (37.5, 21.25), (5.0, 5.5), (60.0, 20.0)):
        iteration = AssemblyTask(Durations((th, 0, th), (tr, 0, tr))).iteration()
        for given_ in ({}, {"human": "g"}, {"human": "w"}, {"human": "b"}, {"human": "g", "robot": "c"}):
            tree = SubgamePerfect().solve(ExtensiveForm().build(iteration, C2, utility), given_)
            direct = small_tree_solution(iteration, C2, utility, given_)
            assert direct == tree and list(direct.plan.items()) == list(tree.plan.items())
    # Figure 4 (t_h = 20 s, t_r = 60 s, C2): after the human's g the robot waits (Eq. 13: it is slower)
    after_g = small_tree_solution(AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration(), C2, utility, {"human": "g"})
    assert after_g.profile.actions == ("g", "w") and after_g.utilities == pytest.approx((4.0, 0.0))


def test_given_actions_off_the_path_are_refused_by_the_trees_error():
    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    d = decision_function("pief", "spe")
    assert small_tree_solution(iteration, C2, UtilityFunction(), {"robot": "g"}) is None
    with pytest.raises(InvalidGameError, match="not on the path from the root"):
        d.decide(iteration, C2, {"robot": "g"})
    with pytest.raises(UnknownActionError, match="expected one of g, w, b"):
        d.decide(iteration, C2, {"human": "x"})
    with pytest.raises(InvalidGameError, match="unknown agent 'nobody'"):
        d.decide(iteration, C2, {"nobody": "g"})


def test_clear_caches_empties_the_subgames_kept_per_shape():
    from hrcopt.core.memo import clear_caches
    from hrcopt.strategies.nash import _PLANS

    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    decision_function("pief", "spe").decide(iteration.with_state(None), C2, {"human": "g"})
    assert len(_PLANS) >= 1
    clear_caches()
    assert len(_PLANS) == 0
    # decided again from nothing kept: the same answer (Figure 4: after the human's g the robot waits)
    assert decision_function("pief", "spe").decide(iteration.with_state(None), C2, {"human": "g"}).profile.actions == ("g", "w")


def _plan_of(iteration, metrics, given_):
    from hrcopt.strategies.nash import _PLANS

    key = (iteration.shape, tuple(given_.items()), UtilityFunction(), metrics.rules_in(iteration))
    return _PLANS.get(key)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([5.0, 20.0, 60.0]) | st.floats(0.001, 1e4), st.sampled_from([5.0, 20.0, 60.0]) | st.floats(0.001, 1e4),
                          st.sampled_from([0.0, 3.0]), st.sampled_from([0.0, 20.0])), min_size=2, max_size=6),
       st.sampled_from(["C1", "C2", "C3"]))
def test_the_compiled_decision_is_the_trees_on_new_durations(durations, case):
    """The decision compiled per shape (made the second time a shape is met: Eq. 7 from the rules'
    duration_rewards, the induction without a chance node) is the tree's, plan order included,
    for Figure 4's task with other durations (ties of t_h and t_r too), under C1, C2 and C3 (a
    human model: Eq. 14 is Eq. 13 or R = 1), after every given human action and from the root."""
    from hrcopt.metrics import C1, C3
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.tasks.decisions import FrameworkRobot

    metrics = {"C1": C1, "C2": C2, "C3": C3}[case]
    utility = UtilityFunction()
    robot = FrameworkRobot(C3, humans={"human": HumanModel(0.6, 0.2)})
    for th, tr, hw, rw in durations:
        task = AssemblyTask(Durations((th, hw, th), (tr, rw, tr)))
        iteration = robot.iteration(task.initial_state()) if case == "C3" else task.iteration()
        for given_ in ({"human": "g"}, {"human": "w"}, {"human": "b"}, {}):
            tree = SubgamePerfect().solve(ExtensiveForm().build(iteration, metrics, utility), given_)
            for _ in range(2):  # the second time the shape is met, the compiled plan decides
                direct = small_tree_solution(iteration, metrics, utility, given_)
                if direct is not None:
                    assert direct == tree and list(direct.plan.items()) == list(tree.plan.items())
            if not given_ and iteration.behaviour:
                continue  # the human drawn by chance at the root: its rows are the rules' (no plan compiled for it)
            assert _plan_of(iteration, metrics, given_).program is not None


class SlowerYields(__import__("hrcopt.metrics.rules", fromlist=["FasterAgentYields"]).FasterAgentYields):
    """Eq. 13 turned around (a subclass with a reward of its own): not compiled, asked as it is."""

    def reward(self, profile, agent, progress, iteration):
        return -super().reward(profile, agent, progress, iteration)


def test_a_rule_of_its_own_is_asked():
    turned = MetricSet("turned", (WeightedReward(("time_to_completion",), SlowerYields()),))
    utility = UtilityFunction()
    for th, tr in ((20.0, 60.0), (60.0, 20.0), (20.0, 60.0)):
        iteration = AssemblyTask(Durations((th, 0, th), (tr, 0, tr))).iteration()
        tree = SubgamePerfect().solve(ExtensiveForm().build(iteration, turned, utility), {"human": "b"})
        assert small_tree_solution(iteration, turned, utility, {"human": "b"}) == tree
    assert _plan_of(iteration, turned, {"human": "b"}).program is None
    # every R turned around: after the human's b the robot's c (G = 1) is worth -t / t_r, its g (G = -1) t / t_r
    assert tree.profile.actions == ("b", "g") and tree.utilities == (pytest.approx(80 / 20), pytest.approx(80 / 60))


def test_a_progressing_action_of_no_time_is_refused_on_the_compiled_path_as_on_the_first():
    utility = UtilityFunction()
    good = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    for _ in range(2):
        small_tree_solution(good, C2, utility, {"human": "g"})
    assert _plan_of(good, C2, {"human": "g"}).program is not None
    # an iteration of the same shape whose robot's g lasts 0 s (Eq. 12 divides by it): the checker's error
    bad = good.with_durations(((20.0, 0.0, 20.0), (0.0, 0.0, 60.0)), 20.0)
    with pytest.raises(InvalidGameError, match="must last > 0 s"):
        small_tree_solution(bad, C2, utility, {"human": "g"})

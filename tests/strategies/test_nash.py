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
    from hrcopt.strategies.nash import _SUBGAMES

    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    decision_function("pief", "spe").decide(iteration.with_state(None), C2, {"human": "g"})
    assert len(_SUBGAMES) >= 1
    clear_caches()
    assert len(_SUBGAMES) == 0
    # decided again from nothing kept: the same answer (Figure 4: after the human's g the robot waits)
    assert decision_function("pief", "spe").decide(iteration.with_state(None), C2, {"human": "g"}).profile.actions == ("g", "w")

"""The two forms of a PIEF tree (Sec. 4.1): the array form the strategies solve and the readable
nodes, built from each other, give the same answers on random trees (hypothesis)."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.core import Action, Agent, UtilityProfile
from hrcopt.core.iteration import Iteration
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.methods import ExtensiveForm
from hrcopt.methods.extensive import GameTree, TreeArrays
from hrcopt.strategies import SubgamePerfect


class NoConstraint:
    def task_progress(self, profile, agent):
        return 0.0


@st.composite
def iteration_trees(draw, max_agents=4, max_actions=5):
    """An iteration of 2-4 agents with 2-5 actions each, some of them chance agents (a
    behaviour), and utilities either small integers (many ties) or continuous."""
    n = draw(st.integers(2, max_agents))
    sizes = [draw(st.integers(2, max_actions)) for _ in range(n)]
    agents = tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{k}", 1.0) for k in range(m))) for i, m in enumerate(sizes))
    behaviour = {}
    for i, m in enumerate(sizes):
        if draw(st.booleans()) and draw(st.booleans()):
            weights = [draw(st.integers(0, 4)) for _ in range(m)]
            if sum(weights) == 0:
                weights[0] = 1
            behaviour[f"a{i}"] = {f"x{k}": w / sum(weights) for k, w in enumerate(weights)}
    ties = draw(st.booleans())
    values = st.integers(-2, 2).map(float) if ties else st.floats(-10, 10, allow_nan=False, allow_subnormal=False)
    sets = tuple(a.action_names for a in agents)
    table = {p: tuple(draw(values) for _ in range(n)) for p in itertools.product(*sets)}
    iteration = Iteration(agents, NoConstraint(), 1.0, behaviour=behaviour)
    return iteration, ExtensiveForm().tree(iteration, UtilityProfile(iteration.agent_names, sets, table))


def prefixes(tree: GameTree):
    """Every way of giving the actions of the first agents (no chance agent given)."""
    yield {}
    node = tree.root
    stack = [(node, {})]
    while stack:
        node, given_ = stack.pop()
        if not hasattr(node, "children"):
            continue
        for action, child in zip(node.actions, node.children):
            more = {**given_, tree.agents[node.agent]: action}
            yield more
            if len(more) < len(tree.agents) - 1:
                stack.append((child, more))


@settings(max_examples=120, deadline=None)
@given(iteration_trees())
def test_array_and_readable_forms_give_the_same_answers(case):
    _, tree = case
    spe = SubgamePerfect()
    for given_ in itertools.islice(prefixes(tree), 40):
        fast = spe.solve(tree, given_)
        readable = spe.solve_readable(tree, given_)
        assert fast.profile == readable.profile
        assert fast.alternatives == readable.alternatives
        assert fast.plan == readable.plan
        assert fast.utilities == pytest.approx(readable.utilities, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(iteration_trees(max_agents=3, max_actions=4))
def test_the_forms_convert_into_each_other(case):
    _, tree = case
    arrays = tree.arrays
    again = TreeArrays.from_root(tree.agents, arrays.root_node())
    for field in ("agent", "first", "actions", "probabilities", "utilities", "history"):
        assert getattr(again, field) == getattr(arrays, field)
    from_root = GameTree(tree.agents, tree.root)
    assert from_root == tree
    assert SubgamePerfect().solve(from_root) == SubgamePerfect().solve(tree)


def test_figure_4_tree_in_array_form():
    """Figure 4: 13 nodes in level order, the human's root, the robot's three nodes, nine leaves."""
    from hrcopt.metrics import C2
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    tree = ExtensiveForm().build(iteration, C2, __import__("hrcopt").UtilityFunction())
    a = tree.arrays
    assert a.agent == (0, 1, 1, 1) + (-1,) * 9
    assert a.first[:4] == (1, 4, 7, 10)
    assert a.history[5] == ("g", "w") and a.utilities[5] == (4.0, 0.0)
    assert a.child(0, "b") == 3
    with pytest.raises(UnknownActionError, match="expected one of g, w, b"):
        a.child(0, "x")
    assert ExtensiveForm().build(iteration, C2, __import__("hrcopt").UtilityFunction()) is tree  # cached


def test_a_tree_needs_one_form():
    with pytest.raises(InvalidGameError, match="one of them"):
        GameTree(("a",))


def test_iterations_whose_utilities_are_one_table_share_one_tree():
    """Eq. 14 makes a C3 iteration a C2 one when t_C2 < t_C1 (Eq. 15) and a C1 one otherwise:
    the iterations of human models whose t_C1, t_C2 choose alike share one tree (C2's, or one
    with C1's utilities), whatever their numbers; an iteration remembers its tree, and a copy
    of it in another state finds the same one."""
    from hrcopt import UtilityFunction
    from hrcopt.metrics import C1, C2, C3
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    task = AssemblyTask(Durations((20, 0, 20), (60, 0, 60)))
    iteration, form, utility = task.iteration(), ExtensiveForm(), UtilityFunction()
    c1, c2 = form.build(iteration, C1, utility), form.build(iteration, C2, utility)
    assert c1 is not c2 and c1.arrays.utilities != c2.arrays.utilities
    faster = [iteration.with_quantities({"t_C1": 30.0, "t_C2": t}) for t in (20.0, 29.9999)]
    assert form.build(faster[0], C3, utility) is form.build(faster[1], C3, utility) is c2
    # R = 1 (a tie goes to C1): one tree for every such model, with C1's utilities
    slower = [form.build(iteration.with_quantities({"t_C1": 30.0, "t_C2": t}), C3, utility) for t in (30.0, 45.5)]
    assert slower[0] is slower[1] and slower[0].arrays.utilities == c1.arrays.utilities
    moved = faster[0].with_state(task.board(2))
    assert "_derived" not in moved.__dict__ and form.build(moved, C3, utility) is c2

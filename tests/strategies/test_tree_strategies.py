"""Pareto optimality and dominance on a perfect-information tree (Sec. 2.2), checked against
their definitions and against the induced normal form on random small trees (hypothesis); the
tree of two humans and a robot, whose induced normal form has 1.6 million cells; and the
refusal, with the size it would need, of a game too large for a strategy that lists profiles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hrcopt import decision_function
from hrcopt.core import Action, Agent, UtilityProfile
from hrcopt.core.iteration import Iteration
from hrcopt.errors import InvalidGameError
from hrcopt.methods import ExtensiveForm
from hrcopt.methods.normal_form import induced_normal_form
from hrcopt.metrics import C1, C2
from hrcopt.strategies import Dominance, Pareto, Stackelberg, SubgamePerfect
from hrcopt.strategies.dominance import tree_survivors
from hrcopt.strategies.pareto import pareto_cells, pareto_outcomes
from hrcopt.tasks.assembly import AssemblyTeamTask


class NoConstraint:
    def task_progress(self, profile, agent):
        return 0.0


@st.composite
def small_trees(draw, max_agents=3, max_actions=3, chance=True):
    n = draw(st.integers(1, max_agents))
    sizes = [draw(st.integers(1, max_actions)) for _ in range(n)]
    agents = tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{k}", 1.0) for k in range(m))) for i, m in enumerate(sizes))
    behaviour = {}
    if chance and n > 1 and draw(st.booleans()):
        i = draw(st.integers(0, n - 1))
        weights = [draw(st.integers(1, 3)) for _ in range(sizes[i])]
        behaviour[f"a{i}"] = {f"x{k}": w / sum(weights) for k, w in enumerate(weights)}
    sets = tuple(a.action_names for a in agents)
    table = {p: tuple(float(draw(st.integers(-3, 3))) for _ in range(n)) for p in itertools.product(*sets)}
    iteration = Iteration(agents, NoConstraint(), 1.0, behaviour=behaviour)
    return ExtensiveForm().tree(iteration, UtilityProfile(iteration.agent_names, sets, table))


def rounded(vectors):
    return {tuple(round(float(x), 9) for x in v) for v in vectors}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(small_trees())
def test_tree_pareto_is_the_pareto_set_of_the_induced_normal_form(tree):
    """The Pareto-optimal outcomes found on the tree are exactly the payoff vectors of the
    Pareto-optimal cells of the induced normal form (its plan profiles), and the profiles
    listed are the same."""
    nf = induced_normal_form(tree)
    assume(nf.payoffs.size // len(tree.agents) <= 5_000)  # the pairwise test on the normal form stays quick
    cells = pareto_cells(nf)
    assert rounded(v for v, _ in pareto_outcomes(tree.arrays)) == rounded(nf.payoffs[c] for c in cells)
    on_tree = Pareto().solve(tree)
    on_nf = Pareto().solve(nf)
    assert set(on_tree.alternatives) == set(on_nf.alternatives)
    assert sum(on_tree.utilities) == pytest.approx(sum(on_nf.utilities))  # the utilitarian choice
    if on_tree.profile is not None:
        assert on_tree.profile in on_tree.alternatives


@settings(max_examples=150, deadline=None)
@given(small_trees())
def test_tree_dominance_keeps_every_subgame_perfect_outcome(tree):
    spe = SubgamePerfect().solve(tree)
    dom = Dominance().solve(tree)
    assert set(spe.alternatives) <= set(dom.alternatives)


def outcomes_allowed(arrays, x, survivors):
    """Brute force: every outcome vector of the subgame at x when agents use surviving actions."""
    if arrays.agent[x] < 0:
        return [np.asarray(arrays.utilities[x])]
    f = arrays.first[x]
    if arrays.probabilities[x] is None:
        return [v for j in survivors[x] for v in outcomes_allowed(arrays, f + j, survivors)]
    per_child = [outcomes_allowed(arrays, f + j, survivors) for j in range(len(arrays.actions[x]))]
    return [sum(p * v for p, v in zip(arrays.probabilities[x], combo)) for combo in itertools.product(*per_child)]


@settings(max_examples=150, deadline=None)
@given(small_trees())
def test_tree_dominance_removes_exactly_the_dominated_actions(tree):
    """At every choice node an action is removed iff another action's worst outcome for the
    acting agent beats its best, over the outcomes the surviving actions below allow."""
    arrays = tree.arrays
    survivors, low, high = tree_survivors(arrays)
    for x, kept in survivors.items():
        i = arrays.agent[x]
        f = arrays.first[x]
        span = []
        for j in range(len(arrays.actions[x])):
            values = [v[i] for v in outcomes_allowed(arrays, f + j, survivors)]
            span.append((min(values), max(values)))
            assert low[f + j][i] == pytest.approx(min(values)) and high[f + j][i] == pytest.approx(max(values))
        for j in range(len(span)):
            dominated = any(span[b][0] > span[j][1] + 1e-12 for b in range(len(span)) if b != j)
            assert (j not in kept) == dominated


def test_one_agent_decision_keeps_the_maximal_actions():
    """The robot reacting to an observed human action: the survivors are the argmax (Eq. 8)."""
    from hrcopt.tasks.assembly import AssemblyTask, Durations

    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    for metrics, table in ((C1, {"g": "g", "w": "g", "b": "c"}), (C2, {"g": "w", "w": "g", "b": "c"})):
        for h, r in table.items():
            sol = decision_function("pief", "dominance").decide(iteration, metrics, {"human": h})
            assert [p["robot"] for p in sol.alternatives] == [r]


def team_leaves(metrics):
    iteration = AssemblyTeamTask().iteration()
    tree = decision_function("pief", "spe").game(iteration, metrics)
    leaves = [(z.history, np.asarray(z.utilities)) for z in tree.Z]
    return iteration, leaves


@pytest.mark.parametrize("metrics", [C1, C2])
def test_pareto_on_the_team_tree(metrics):
    """Two humans and a robot, nobody's action observed: 27 leaves, no chance node, so the
    achievable outcomes are the leaves and the Pareto set is the undominated leaves."""
    iteration, leaves = team_leaves(metrics)
    sol = decision_function("pief", "pareto").decide(iteration, metrics)
    expected = {h for h, v in leaves if not any(np.all(w >= v) and np.any(w > v) for _, w in leaves)}
    assert {p.actions for p in sol.alternatives} == expected
    best = max(sum(v) for h, v in leaves if h in expected)
    assert sum(sol.utilities) == pytest.approx(best)


@pytest.mark.parametrize("metrics", [C1, C2])
def test_dominance_on_the_team_tree(metrics):
    iteration, leaves = team_leaves(metrics)
    sol = decision_function("pief", "dominance").decide(iteration, metrics)
    spe = decision_function("pief", "spe").decide(iteration, metrics)
    assert set(spe.alternatives) <= set(sol.alternatives)
    # the robot's reaction to every pair of human actions keeps its best actions only
    tree = decision_function("pief", "spe").game(iteration, metrics)
    survivors, _, _ = tree_survivors(tree.arrays)
    arrays = tree.arrays
    for x, kept in survivors.items():
        if arrays.agents[arrays.agent[x]] == "robot":
            own = [arrays.utilities[arrays.first[x] + j][2] for j in range(3)]
            assert kept == tuple(j for j in range(3) if own[j] >= max(own) - 1e-12)


def test_induced_normal_form_too_large_is_refused_with_its_size():
    """Four agents with four actions: the last agent alone has 4**64 plans."""
    agents = tuple(Agent(f"a{i}", "robot", tuple(Action(f"x{k}", 1.0) for k in range(4))) for i in range(4))
    sets = tuple(a.action_names for a in agents)
    rng = np.random.default_rng(0)
    table = {p: tuple(rng.normal(size=4)) for p in itertools.product(*sets)}
    iteration = Iteration(agents, NoConstraint(), 1.0)
    tree = ExtensiveForm().tree(iteration, UtilityProfile(iteration.agent_names, sets, table))
    with pytest.raises(InvalidGameError, match=r"has [\d,]+ cells .*more than 2,000,000"):
        Stackelberg().solve(tree)
    # the tree strategies do not list plan profiles: they answer
    assert Pareto().solve(tree).alternatives
    assert Dominance().solve(tree).alternatives


def test_dominance_on_a_large_normal_form_is_refused_with_its_size():
    iteration, _ = team_leaves(C2)
    nf = induced_normal_form(decision_function("pief", "spe").game(iteration, C2))
    with pytest.raises(InvalidGameError, match=r"19,683 of them\) compares [\d,]+ utilities"):
        Dominance().solve(nf)
    with pytest.raises(InvalidGameError, match=r"compares [\d,]+ pairs"):
        Pareto().solve(nf)

"""Strategies checked against game theory on random small games (hypothesis)."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.core import Action, Agent, UtilityProfile
from hrcopt.core.iteration import Iteration
from hrcopt.methods import ExtensiveForm
from hrcopt.methods.extensive import Decision, GameTree, Terminal
from hrcopt.methods.normal_form import NormalFormGame, induced_normal_form
from hrcopt.strategies import Dominance, Pareto, PureNash, Stackelberg, SubgamePerfect
from hrcopt.strategies.dominance import eliminate_dominated
from hrcopt.strategies.nash import pure_nash_cells
from hrcopt.strategies.pareto import pareto_cells


class NoConstraint:
    def task_progress(self, profile, agent):
        return 0.0


@st.composite
def matrix_games(draw, max_agents=3, max_actions=3):
    n = draw(st.integers(2, max_agents))
    shape = tuple(draw(st.integers(1, max_actions)) for _ in range(n))
    # Small integer payoffs make ties (and several equilibria) frequent.
    values = draw(st.lists(st.integers(-3, 3), min_size=int(np.prod(shape)) * n, max_size=int(np.prod(shape)) * n))
    payoffs = np.array(values, dtype=float).reshape(shape + (n,))
    agents = tuple(f"a{i}" for i in range(n))
    return NormalFormGame(agents, tuple(tuple(f"s{k}" for k in range(m)) for m in shape), payoffs)


@st.composite
def trees(draw, max_agents=3, max_actions=3):
    n = draw(st.integers(1, max_agents))
    agents = tuple(
        Agent(f"a{i}", "robot", tuple(Action(f"x{k}", 1.0) for k in range(draw(st.integers(1, max_actions))))) for i in range(n)
    )
    sets = tuple(a.action_names for a in agents)
    table = {p: tuple(float(draw(st.integers(-3, 3))) for _ in range(n)) for p in itertools.product(*sets)}
    iteration = Iteration(agents, NoConstraint(), 1.0)
    return ExtensiveForm().tree(iteration, UtilityProfile(iteration.agent_names, sets, table))


def is_best_response(game: NormalFormGame, cell, agent) -> bool:
    """Eq. 9: no other strategy of ``agent`` does strictly better against the others."""
    u = game.payoffs[cell][agent]
    for alt in range(game.shape[agent]):
        other = list(cell)
        other[agent] = alt
        if game.payoffs[tuple(other)][agent] > u + 1e-12:
            return False
    return True


@settings(max_examples=150, deadline=None)
@given(matrix_games())
def test_nash_profiles_are_mutual_best_responses(game):
    cells = pure_nash_cells(game)
    for cell in cells:
        assert all(is_best_response(game, cell, i) for i in range(len(game.agents)))
    # and every mutual best response is found
    every = [c for c in game.profiles() if all(is_best_response(game, c, i) for i in range(len(game.agents)))]
    assert sorted(cells) == sorted(every)


@settings(max_examples=150, deadline=None)
@given(matrix_games())
def test_elimination_keeps_every_equilibrium(game):
    keep = eliminate_dominated(game)
    for cell in pure_nash_cells(game):
        assert all(cell[i] in keep[i] for i in range(len(cell)))


@settings(max_examples=150, deadline=None)
@given(matrix_games())
def test_pareto_profiles_are_not_dominated(game):
    cells = pareto_cells(game)
    assert cells, "a finite game always has a Pareto-optimal profile"
    for cell in cells:
        v = game.payoffs[cell]
        for other in game.profiles():
            w = game.payoffs[other]
            assert not (np.all(w >= v) and np.any(w > v))
    sol = Pareto().solve(game)
    assert sol.profile in sol.alternatives


@settings(max_examples=150, deadline=None)
@given(matrix_games(max_agents=2))
def test_stackelberg_leader_does_at_least_as_well_as_any_pure_nash(game):
    nash = pure_nash_cells(game)
    sol = Stackelberg().solve(game)
    for cell in nash:
        assert sol.utilities[0] >= game.payoffs[cell][0] - 1e-12
    # the follower best-responds in the Stackelberg outcome
    cell = tuple(game.strategies[i].index(a) for i, a in enumerate(sol.profile.actions))
    assert is_best_response(game, cell, 1)


def subgame_perfect(tree: GameTree, plan) -> bool:
    """At every choice node the planned action maximises the acting agent's value, given
    the plan in the subgames below (the definition of SPNE, Sec. 4.2)."""

    def value(node):
        if isinstance(node, Terminal):
            return np.asarray(node.utilities)
        return value(node.child(plan[node.history]))

    for node in tree.H:
        assert isinstance(node, Decision)
        chosen = value(node)[node.agent]
        if any(value(c)[node.agent] > chosen + 1e-12 for c in node.children):
            return False
    return True


@settings(max_examples=150, deadline=None)
@given(trees())
def test_backward_induction_is_subgame_perfect(tree):
    sol = SubgamePerfect().solve(tree)
    assert subgame_perfect(tree, sol.plan)
    assert sol.profile in sol.alternatives
    # its outcome is a Nash equilibrium of the induced normal form (small trees: the induced
    # form of a 3-agent tree with 3 actions each has 1.6 million cells)
    if len(tree.H) > 7:
        return
    nf = induced_normal_form(tree)
    outcomes = {nf.action_profile(c) for c in pure_nash_cells(nf)}
    assert sol.profile in outcomes


@settings(max_examples=100, deadline=None)
@given(trees(max_agents=2))
def test_every_spe_outcome_is_reached_by_some_tie_break(tree):
    """``alternatives`` equals the set of outcomes of all subgame-perfect plans (brute force)."""
    sol = SubgamePerfect().solve(tree)
    nodes = [n for n in tree.H]
    found = set()
    for choice in itertools.product(*(n.actions for n in nodes)):
        plan = {n.history: a for n, a in zip(nodes, choice)}
        if subgame_perfect(tree, plan):
            node = tree.root
            while isinstance(node, Decision):
                node = node.child(plan[node.history])
            found.add(node.history)
    assert {p.actions for p in sol.alternatives} == found


@settings(max_examples=100, deadline=None)
@given(matrix_games())
def test_pure_nash_and_dominance_solutions_are_consistent(game):
    dom = Dominance().solve(game)
    nash = pure_nash_cells(game)
    if nash:
        sol = PureNash().solve(game)
        assert sol.profile in sol.alternatives
        profiles = set(dom.alternatives)
        assert all(game.action_profile(c) in profiles for c in nash)

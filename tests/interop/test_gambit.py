"""Export of iteration trees to Gambit's .efg format: parsed back by our reader (always) and by
Gambit itself (pygambit), whose equilibria are compared with our backward induction (Sec. 4.2)
on the paper's trees (Figure 4, C1-C3) and on random perfect-information trees."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import paper_grid
from hrcopt.interop.gambit import efg_number, infoset_label, read_efg, to_efg, write_efg
from hrcopt.methods.extensive import Decision, GameTree, Terminal
from hrcopt.scenario import load_scenario
from hrcopt.strategies import SubgamePerfect

N_RANDOM_TREES = 150  # checked in every subgame by Gambit
N_LOGIT_TREES = 12
N_STRATEGIC_TREES = 60  # solved by Gambit itself (logit_solve is slow: seconds per tree)


def paper_tree(case: str, model=None, chance: bool = False) -> GameTree:
    scenario = load_scenario(f"assembly_{case.lower()}")
    if model is not None:
        scenario = scenario.with_behaviour("human", model.probabilities)
    iteration = scenario.iteration(behaviour=chance)
    return scenario.decision_function().game(iteration, scenario.metric_set())


def random_tree(rng: np.random.Generator, players: int, depth: int, chance: bool) -> GameTree:
    """A random tree: at each node a random agent (or, with ``chance``, sometimes a chance node
    of random probabilities) with 2 or 3 actions; continuous random payoffs (generic: a unique
    subgame-perfect equilibrium)."""

    def build(history: tuple[str, ...], level: int):
        if level == depth or (level > 0 and rng.random() < 0.15):
            return Terminal(history, tuple(float(x) for x in rng.normal(size=players).round(6)))
        actions = tuple(f"a{k}" for k in range(int(rng.integers(2, 4))))
        agent = int(rng.integers(players))
        children = tuple(build(history + (a,), level + 1) for a in actions)
        if chance and rng.random() < 0.3:
            p = rng.dirichlet(np.ones(len(actions))).round(3)
            p[-1] = round(1 - p[:-1].sum(), 3)
            if p[-1] > 0:
                return Decision(history, agent, actions, children, tuple(float(x) for x in p))
        return Decision(history, agent, actions, children)

    return GameTree(tuple(f"agent{i}" for i in range(players)), build((), 0))


def random_iteration_tree(rng: np.random.Generator, players: int, chance: bool, max_actions: int = 4) -> GameTree:
    """A random tree of the kind an iteration produces (Sec. 4.1): the agents act in turn, each
    once, agent i at depth i, with 2 to ``max_actions`` actions at each node (not the same number everywhere);
    with ``chance`` some agents' nodes are chance nodes (stochastic agents); generic payoffs."""
    stochastic = [chance and rng.random() < 0.4 for _ in range(players)]
    stochastic[-1] = False  # someone must choose at the end

    def build(history: tuple[str, ...]):
        level = len(history)
        if level == players:
            return Terminal(history, tuple(float(x) for x in rng.normal(size=players).round(6)))
        actions = tuple(f"a{k}" for k in range(int(rng.integers(2, max_actions + 1))))
        children = tuple(build(history + (a,)) for a in actions)
        if stochastic[level]:
            p = rng.dirichlet(np.ones(len(actions))).round(3)
            p[-1] = round(1 - p[:-1].sum(), 3)
            if p[-1] > 0:
                return Decision(history, level, actions, children, tuple(float(x) for x in p))
        return Decision(history, level, actions, children)

    return GameTree(tuple(f"agent{i}" for i in range(players)), build(()))


def same_tree(a: GameTree, b: GameTree) -> bool:
    if a.agents != b.agents:
        return False
    pairs = [(a.root, b.root)]
    while pairs:
        x, y = pairs.pop()
        if type(x) is not type(y) or x.history != y.history:
            return False
        if isinstance(x, Terminal):
            if x.utilities != y.utilities:
                return False
            continue
        if (x.agent, x.actions, x.is_chance) != (y.agent, y.actions, y.is_chance):
            return False
        if x.is_chance and not np.allclose(x.probabilities, y.probabilities, atol=1e-12):
            return False
        pairs.extend(zip(x.children, y.children))
    return True


# ---- our own reader: no dependency ----------------------------------------------------------


def test_figure4_tree_text():
    text = to_efg(paper_tree("C1"), title="Figure 4")
    assert text.startswith('EFG 2 R "Figure 4" { "human" "robot" }')
    assert 'p "human:(root)" 1 1 "(root)" { "g" "w" "b" } 0' in text
    assert 't "" 9 "b/c" { -4, 1.3333333333333333 }' in text  # Figure 4: -4 and 1.33
    assert text.count("\nt ") == 9 and text.count("\np ") == 4


@pytest.mark.parametrize("case", ["C1", "C2", "C3"])
def test_paper_trees_round_trip(case, tmp_path):
    tree = paper_tree(case)
    path = write_efg(tree, tmp_path / f"{case}.efg")
    assert same_tree(read_efg(path.read_text()), tree)
    chance = paper_tree("C3", paper_grid()[30], chance=True)
    assert same_tree(read_efg(to_efg(chance)), chance)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 3), st.integers(1, 4), st.booleans(), st.integers(0, 2**32 - 1))
def test_random_trees_round_trip(players, depth, chance, seed):
    tree = random_tree(np.random.default_rng(seed), players, depth, chance)
    assert same_tree(read_efg(to_efg(tree)), tree)


@pytest.mark.parametrize("x, text", [(4.0, "4"), (-4.0, "-4"), (80 / 60, "1.3333333333333333"), (1e-7, "944473296573929/9444732965739290427392")])
def test_numbers_are_exact(x, text):
    assert efg_number(x) == text
    from fractions import Fraction

    assert float(Fraction(text)) == x


def test_bad_inputs():
    with pytest.raises(InvalidGameError):
        efg_number(float("nan"))
    with pytest.raises(InvalidGameError, match="GameTree"):
        to_efg("not a tree")  # type: ignore[arg-type]
    with pytest.raises(InvalidGameError, match="header"):
        read_efg("NFG 1 R")


# ---- Gambit itself --------------------------------------------------------------------------


def gambit():
    return pytest.importorskip("pygambit", reason="pygambit (Gambit's Python API) is needed to check the .efg files in Gambit")


def gambit_game(tree: GameTree):
    return gambit().read_efg(io.StringIO(to_efg(tree)))


def gambit_choices(tree: GameTree) -> dict[tuple[str, ...], str]:
    """Gambit's logit-QRE limit (``logit_solve``): in a perfect-information game with generic
    payoffs it converges to the unique subgame-perfect equilibrium (the limit of the agent
    logit QRE is a sequential equilibrium, McKelvey and Palfrey 1998), with a choice at every
    node, reached or not. Returned as history -> the action of highest probability."""
    gbt = gambit()
    game = gambit_game(tree)
    (eq,) = gbt.nash.logit_solve(game).equilibria
    choices = {}
    histories = {infoset_label(n.history): n.history for n in tree.H}
    for player in game.players:
        for infoset in player.infosets:
            probabilities = [float(eq[a]) for a in infoset.actions]
            assert max(probabilities) > 0.999
            choices[histories[infoset.label]] = list(infoset.actions)[int(np.argmax(probabilities))].label
    return choices


def our_plan(tree: GameTree) -> dict:
    return dict(SubgamePerfect().solve(tree).plan)


def gambit_regret_of_our_plan(tree: GameTree, plan: dict | None = None) -> float:
    """The largest gain any player could get by deviating from our plan (0 for a Nash
    equilibrium), computed by Gambit (``max_regret``) on its own reading of the file."""
    game = gambit_game(tree)
    profile = game.mixed_behavior_profile(rational=False)
    plan = our_plan(tree) if plan is None else plan
    histories = {infoset_label(n.history): n.history for n in tree.H}
    for player in game.players:
        for infoset in player.infosets:
            for action in infoset.actions:
                profile[action] = 1.0 if action.label == plan[histories[infoset.label]] else 0.0
    return float(profile.max_regret())


def gambit_subgame_regret(tree: GameTree, plan: dict | None = None) -> float:
    """Sec. 4.2's definition of an SPNE checked by Gambit, node by node: in the subgame rooted
    at each choice node h (the tree below h), Gambit's regret of our plan at h itself
    (``infoset_regret``: the best gain of the agent at h by another action, the plan being
    followed afterwards). By the one-shot deviation principle of finite perfect-information
    games, all of them 0 is exactly "the plan's restriction to every subgame is a Nash
    equilibrium". (``max_regret`` over whole strategies would need Gambit's strategic form,
    whose size explodes with 4 agents: 4^64 plans for the last one.)"""
    plan = our_plan(tree) if plan is None else plan
    worst = 0.0
    for node in tree.H:
        if node.is_chance:
            continue
        game = gambit_game(GameTree(tree.agents, node))
        profile = game.mixed_behavior_profile(rational=False)
        histories = {infoset_label(n.history): n.history for n in GameTree(tree.agents, node).H}
        root = None
        for player in game.players:
            for infoset in player.infosets:
                for action in infoset.actions:
                    profile[action] = 1.0 if action.label == plan[histories[infoset.label]] else 0.0
                if infoset.label == infoset_label(node.history):
                    root = infoset
        assert root is not None
        worst = max(worst, float(profile.infoset_regret(root)))
    return worst


def test_gambit_reads_the_file_as_written():
    tree = paper_tree("C1")
    game = gambit_game(tree)
    assert [p.label for p in game.players] == ["human", "robot"]
    assert len(game.outcomes) == 9
    payoffs = sorted(tuple(float(o[p]) for p in game.players) for o in game.outcomes)
    assert payoffs == sorted(tuple(z.utilities) for z in tree.Z)


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_gambit_spe_on_the_paper_trees(case):
    tree = paper_tree(case)
    assert gambit_choices(tree) == our_plan(tree)
    assert gambit_regret_of_our_plan(tree) == pytest.approx(0, abs=1e-9)


def test_gambit_spe_on_the_c3_trees_with_a_stochastic_human():
    """C3 with the human as a chance node of (I1, I2, I3), on a spread of the paper's grid at
    ratio 1:3 (t_h = 20, t_r = 60): Gambit's robot reactions are ours."""
    for model in paper_grid()[::4]:
        tree = paper_tree("C3", model, chance=True)
        assert gambit_choices(tree) == our_plan(tree), model


def test_gambit_finds_our_spe_on_random_trees():
    """Gambit computes the equilibrium itself (logit QRE limit) on random iteration trees of two
    and three agents, some with stochastic agents: its choice at every node is ours."""
    rng = np.random.default_rng(2021)
    for k in range(N_LOGIT_TREES):
        tree = random_iteration_tree(rng, 2 + k % 2, chance=k % 3 == 0, max_actions=3)
        assert gambit_choices(tree) == our_plan(tree), to_efg(tree)


def test_gambit_confirms_our_spe_in_every_subgame_of_random_trees():
    """On random iteration trees of two to four agents: in every subgame, Gambit finds no
    player who gains by deviating from our backward-induction plan (Sec. 4.2: an SPNE)."""
    rng = np.random.default_rng(1606)
    for k in range(N_RANDOM_TREES):
        tree = random_iteration_tree(rng, 2 + k % 3, chance=k % 3 == 0)
        assert gambit_subgame_regret(tree) == pytest.approx(0, abs=1e-9), to_efg(tree)


def test_gambit_finds_no_profitable_deviation_from_our_plan_on_small_random_trees():
    """Nash in the whole game (Gambit's ``max_regret`` over whole strategies, via its strategic
    form): on random trees of two agents, and of three with two actions each."""
    rng = np.random.default_rng(1)
    for k in range(N_STRATEGIC_TREES):
        players, actions = (2, 3) if k % 2 else (3, 2)
        tree = random_iteration_tree(rng, players, chance=k % 3 == 0, max_actions=actions)
        assert gambit_regret_of_our_plan(tree) == pytest.approx(0, abs=1e-9), to_efg(tree)


def test_gambit_sees_a_wrong_plan():
    """The check has teeth: flipping one choice of the plan off the equilibrium is caught."""
    tree = paper_tree("C1")
    plan = our_plan(tree)
    plan[("b",)] = "g"  # the robot would place a cube on top of the human's error
    assert gambit_regret_of_our_plan(GameTree(tree.agents, tree.node(("b",))), plan) > 0.1
    assert gambit_subgame_regret(tree, plan) == pytest.approx(80 / 60 * 2)  # -1.33 instead of +1.33
    assert gambit_subgame_regret(tree) == 0.0

"""The paper's robot on the assembly task, on the paper's own numbers (Figure 4, Table 3,
Sec. 5.2-5.4)."""

from __future__ import annotations

import pytest

from hrcopt.core import DecisionFunction
from hrcopt.errors import HrcoptError, InvalidDurationError, InvalidProbabilityError, UnknownActionError, UnknownNameError
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.methods import ExtensiveForm, NormalForm
from hrcopt.strategies import Dominance, Pareto, Stackelberg, SubgamePerfect, get_strategy
from hrcopt.metrics import TimePerUnit
from hrcopt.tasks.assembly import (
    C1,
    C2,
    C3,
    AssemblyTask,
    Durations,
    replay,
    robot,
)

FIG4 = Durations((20, 0, 20), (60, 0, 60))


def test_figure4_utilities_c1():
    """Figure 4A: t_h = 20, t_r = 60, t = 80: human 4, 0, -4; robot +-1.33."""
    task = AssemblyTask(FIG4)
    assert task.iteration_time == 80
    agent = robot("C1", FIG4)
    u = agent.decision.utility.utility_profile(agent.iteration, C1)
    assert [u[(h, "g")][0] for h in "gwb"] == [4.0, 0.0, -4.0]
    assert u[("g", "g")][1] == pytest.approx(80 / 60)
    assert u[("b", "c")][1] == pytest.approx(1.33, abs=0.005)
    assert u[("g", "c")][1] == pytest.approx(-1.33, abs=0.005)
    assert u[("b", "g")][1] == pytest.approx(-1.33, abs=0.005)
    assert all(u[(h, "w")][1] == 0.0 for h in "gwb")


def test_reactions_c1_c2():
    """Sec. 5.2: C1 g->g, w->g, b->c. Sec. 5.3.2: C2 g->w, w->g, b->c."""
    assert robot("C1", FIG4).reactions == {"g": "g", "w": "g", "b": "c"}
    assert robot("C2", FIG4).reactions == {"g": "w", "w": "g", "b": "c"}
    # Figure 4B: the robot's good action after a human good one is penalised.
    assert robot("C2", FIG4).decide("g").utilities["g"] == pytest.approx(-4 / 3)


@pytest.mark.parametrize(
    "t_r, robot_u, human_u", [(15, 2, 2), (22.5, 1.67, 2.5), (30, 1.5, 3), (45, 1.33, 4), (60, 1.25, 5), (75, 1.2, 6)]
)
def test_published_simulation_payoffs(t_r, robot_u, human_u):
    """The authors' payoffs for t_h = 15 and t = t_h + t_r (C1, good actions)."""
    agent = robot("C1", Durations((15, 0, 15), (t_r, 0, t_r)))
    u = agent.decision.utility.action_utilities(agent.iteration, C1, ("g", "g"))
    assert round(u[0], 2) == human_u
    assert round(u[1], 2) == robot_u


def test_table3_replay():
    """Table 3: b, g, g with t_h = 20, t_r = 60, robot wait 20 s: 160 s (C1, 2 iterations)
    and 140 s (C2, 3 iterations)."""
    durations = Durations((20, 0, 20), (60, 20, 60))
    c2 = replay(robot("C2", durations), "bgg")
    assert [(r.human, r.robot, r.time) for r in c2] == [("b", "c", 80), ("g", "w", 40), ("g", None, 20)]
    assert sum(r.time for r in c2) == 140
    c1 = replay(robot("C1", durations), "bgg", cubes=2)
    assert [(r.human, r.robot, r.time) for r in c1] == [("b", "c", 80), ("g", "g", 80)]
    assert sum(r.time for r in c1) == 160


def test_c3_choice_by_hand():
    """C3 with t_h = {15, 0, 15}, t_r = {45, 0, 45}. I1 = 0.8, I2 = 0.1 (I3 = 0.1):
    t_C2 = (0.8*15 + 0.1*45 + 0.1*60) / 0.9 = 25, t_C1 = (0.8*60 + 0.1*45 + 0.1*60) / 1.7
    = 34.4118 -> C2's reactions. I1 = 0.1, I2 = 0.2 (I3 = 0.7): t_C2 = (1.5 + 9 + 42) / 0.3
    = 175, t_C1 = (6 + 9 + 42) / 0.4 = 142.5 -> C1's reactions."""
    durations = Durations((15, 0, 15), (45, 0, 45))
    fast = robot("C3", durations, HumanModel(0.8, 0.1))
    assert fast.quantities == {"t_C1": pytest.approx(34.4118), "t_C2": pytest.approx(25.0)}
    assert fast.reactions == robot("C2", durations).reactions
    slow = robot("C3", durations, HumanModel(0.1, 0.2))
    assert slow.quantities == {"t_C1": pytest.approx(142.5), "t_C2": pytest.approx(175.0)}
    assert slow.reactions == robot("C1", durations).reactions


def test_reactions_are_the_ones_solved_afresh():
    """Over the paper's grid, a robot's reactions (cached trees and solutions shared by robots
    whose utility tables are equal: Eq. 14 makes a C3 robot a C1 or a C2 robot) equal those
    backward induction gives on the robot's own tree, built with every cache emptied."""
    from hrcopt.core.memo import clear_caches

    durations = Durations.from_ratio(3)
    for model in paper_grid():
        for case in ("C1", "C2", "C3"):
            shared = robot(case, durations, model).reactions
            clear_caches()
            agent = robot(case, durations, model)
            seen = agent.iteration.without_behaviour(("human",))
            tree = agent.decision.method.build(seen, agent.case, agent.decision.utility)
            assert shared == {h: agent.decision.strategy.solve(tree, {"human": h}).profile["robot"] for h in "gwb"}


def test_c3_tie_goes_to_c1():
    """Eq. 14 with t_C2 = t_C1 (I1 = 0: the two tables only differ after a good action)."""
    durations = Durations.from_ratio(3)
    agent = robot("C3", durations, HumanModel(0.0, 0.4))
    assert agent.quantities["t_C1"] == agent.quantities["t_C2"]
    assert agent.reactions == robot("C1", durations).reactions


def test_eq13_strict_at_equal_times():
    """Eq. 13 penalises only a *slower* agent (t_i',a' < t_i,a): at the ratio 1:1 C2's table is
    C1's. (The authors' 1:1 parameter file penalised the robot anyway; C3 picks C1 at 1:1 in
    both readings, since t_C1 <= t_C2 there, so no published number depends on it.)"""
    d = Durations.from_ratio(1)
    assert robot("C2", d).reactions == robot("C1", d).reactions
    assert all(robot("C3", d, m).reactions == robot("C1", d).reactions for m in paper_grid())


def test_eq15_matches_the_formula_of_the_task_on_grid():
    """Eq. 15 for the assembly task, by hand: with the C1 reactions g->g, w->g, b->c and the C2
    ones g->w, w->g, b->c (N_c the cubes placed),
    t_C2 = [I1 (t_h,g + t_r,w) + I2 (t_h,w + t_r,g) + I3 (t_h,b + t_r,c)] / (I1 + I2),
    t_C1 = [I1 (t_h,g + t_r,g) + I2 (t_h,w + t_r,g) + I3 (t_h,b + t_r,c)] / (2 I1 + I2),
    equal to what the robot computes for C3 (the generic quantity), on the 65 models."""
    for k in (1.5, 3, 5):
        d = Durations.from_ratio(k)
        (hg, hw, hb), (rg, rw, rc) = d.human, d.robot
        for m in paper_grid():
            i1, i2, i3 = m.i1, m.i2, m.i3
            t_c2 = (i1 * (hg + rw) + i2 * (hw + rg) + i3 * (hb + rc)) / (i1 + i2)
            t_c1 = (i1 * (hg + rg) + i2 * (hw + rg) + i3 * (hb + rc)) / (2 * i1 + i2)
            assert robot("C3", d, m).quantities == {"t_C1": round(t_c1, 4), "t_C2": round(t_c2, 4)}


def test_c3_reads_quantities_c1_and_c2_do_not():
    """A metric set declares the quantities it needs; the robot computes them only then."""
    assert C1.quantities == () and C2.quantities == ()
    assert [q.name for q in C3.quantities] == ["t_C1", "t_C2"]
    assert all(isinstance(q, TimePerUnit) for q in C3.quantities)
    assert robot("C2", FIG4, HumanModel(0.5, 0.3)).quantities == {}


def test_changing_metric_is_one_object():
    """The same task, method and strategy; only the MetricSet passed in changes."""
    task = AssemblyTask(FIG4)
    d = DecisionFunction(ExtensiveForm(), SubgamePerfect())
    iteration = task.iteration().with_quantities({"t_C1": 10.0, "t_C2": 5.0})
    chosen = {m.name: d.decide(iteration, m, {"human": "g"}).profile["robot"] for m in (C1, C2, C3)}
    assert chosen == {"C1": "g", "C2": "w", "C3": "w"}


@pytest.mark.parametrize(
    "strategy, method",
    [(s, ExtensiveForm()) for s in ("spe", "nash", "dominance", "pareto", "stackelberg")]
    + [(s, NormalForm()) for s in ("nash", "dominance", "pareto", "stackelberg")],
)
def test_every_strategy_gives_the_paper_reactions(strategy, method):
    """With the human's action observed, each strategy reduces to the robot's best response
    (backward induction needs a tree, so it has no normal-form case)."""
    d = DecisionFunction(method, get_strategy(strategy))
    iteration = AssemblyTask(FIG4).iteration()
    for metrics, table in ((C1, {"g": "g", "w": "g", "b": "c"}), (C2, {"g": "w", "w": "g", "b": "c"})):
        got = {h: d.decide(iteration, metrics, {"human": h}).profile["robot"] for h in "gwb"}
        assert got == table


def test_subgame_perfect_whole_tree_path():
    """Without an observed action, backward induction predicts the human's good action."""
    agent = robot("C2", FIG4)
    solution = SubgamePerfect().solve(agent.game)
    assert solution.profile.actions == ("g", "w")
    assert solution.plan[("b",)] == "c" and solution.plan[("w",)] == "g"


def test_chance_node_expected_utility():
    """A stochastic human (Sec. 5.4.1) becomes a chance node; values are expectations."""
    task = AssemblyTask(FIG4)
    model = HumanModel(0.5, 0.25)
    d = DecisionFunction(ExtensiveForm(), SubgamePerfect())
    tree = d.game(task.iteration().with_behaviour({"human": model.probabilities}), C1)
    assert tree.root.is_chance
    solution = SubgamePerfect().solve(tree)
    assert solution.profile is None
    assert solution.utilities[0] == pytest.approx(0.5 * 4 + 0.25 * 0 + 0.25 * -4)
    assert solution.utilities[1] == pytest.approx(4 / 3)


def test_stackelberg_and_dominance_on_tree():
    agent = robot("C1", FIG4)
    assert Stackelberg().solve(agent.game).profile.actions == ("g", "g")
    assert Dominance().solve(agent.game, {"human": "b"}).profile.actions == ("b", "c")
    pareto = Pareto().solve(agent.game, {"human": "w"})
    assert pareto.profile.actions == ("w", "g")


def test_pief_tuple_functions():
    """chi, rho, sigma and H, Z of Sec. 4.1 on Figure 4's tree."""
    tree = robot("C1", FIG4).game
    assert len(tree.H) == 4 and len(tree.Z) == 9
    assert tree.rho(()) == "human" and tree.rho(("g",)) == "robot"
    assert tree.chi(()) == ("g", "w", "b")
    assert tree.sigma(("b",), "c").utilities[1] == pytest.approx(4 / 3)


def test_bad_input_errors():
    with pytest.raises(UnknownNameError, match="C4"):
        robot("C4", FIG4)
    with pytest.raises(UnknownActionError, match="'x'"):
        robot("C1", FIG4).decide("x")
    with pytest.raises(InvalidDurationError, match="-5"):
        Durations((-5, 0, 15), (45, 0, 45))
    with pytest.raises(InvalidProbabilityError, match="I1 \\+ I2"):
        HumanModel(0.7, 0.5)
    with pytest.raises(InvalidProbabilityError, match="1.5"):
        HumanModel(1.5, 0)
    with pytest.raises(HrcoptError, match="reads t_C1, t_C2 \\(Eq. 15\\).*give a human model"):
        robot("C3", FIG4)
    assert len(paper_grid()) == 65


def test_a_users_own_metric_changes_the_choice_and_nothing_else():
    """The README's example: a reward rule of the user's, in a MetricSet, is the only change."""
    from hrcopt import MetricSet, WeightedReward, decision_function

    class LetTheHumanFindErrors:
        def reward(self, profile, agent, progress, iteration):
            return -1.0 if agent == 1 and profile.actions[1] == "c" else 1.0

    learning = MetricSet("learning", (WeightedReward(("human_learning",), LetTheHumanFindErrors()),))
    d = decision_function("pief", "spe")
    iteration = AssemblyTask(FIG4).iteration()
    assert d.decide(iteration, C1, {"human": "b"}).profile["robot"] == "c"
    assert d.decide(iteration, learning, {"human": "b"}).profile["robot"] == "w"
    # Eq. 12 with R = -1 for the correction: (1/60) * 1 * (-1) * 80
    assert d.decide(iteration, learning, {"human": "b"}).alternatives[0].actions == ("b", "w")
    u = d.utility.action_utilities(iteration, learning, ("b", "c"))
    assert u[1] == pytest.approx(-80 / 60)

"""The framework on the paper's own numbers (Figure 4, Table 3, Sec. 5.2-5.4)."""

from __future__ import annotations

import json

import pytest

from hrcopt.core import DecisionFunction
from hrcopt.errors import HrcoptError, InvalidDurationError, InvalidProbabilityError, UnknownActionError, UnknownNameError
from hrcopt.humans import HumanModel, paper_grid
from hrcopt.methods import ExtensiveForm, NormalForm
from hrcopt.strategies import Dominance, Pareto, Stackelberg, SubgamePerfect, get_strategy
from hrcopt.tasks.assembly import (
    C1,
    C2,
    C3,
    AssemblyTask,
    Durations,
    replay,
    robot,
    time_per_cube,
)

from .conftest import cli_json, run_cli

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


def test_eq15_matches_design_formula_on_grid():
    """Eq. 15 evaluated for the task (DESIGN.md 2), on the 65 models and three ratios."""
    for k in (1.5, 3, 5):
        d = Durations.from_ratio(k)
        c1, c2 = robot("C1", d).reactions, robot("C2", d).reactions
        (hg, hw, hb), (rg, rw, rc) = d.human, d.robot
        for m in paper_grid():
            i1, i2, i3 = m.i1, m.i2, m.i3
            t_c2 = (i1 * (hg + rw) + i2 * (hw + rg) + i3 * (hb + rc)) / (i1 + i2)
            t_c1 = (i1 * (hg + rg) + i2 * (hw + rg) + i3 * (hb + rc)) / (2 * i1 + i2)
            assert time_per_cube(c2, d, m) == round(t_c2, 4)
            assert time_per_cube(c1, d, m) == round(t_c1, 4)


def test_changing_metric_is_one_object():
    """The same task, method and strategy; only the MetricSet passed in changes."""
    task = AssemblyTask(FIG4)
    d = DecisionFunction(ExtensiveForm(), SubgamePerfect())
    iteration = task.iteration({"t_C1": 10.0, "t_C2": 5.0})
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
    tree = d.game(task.iteration(model=model), C1)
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
    with pytest.raises(HrcoptError, match="C3 needs the human model"):
        robot("C3", FIG4)
    assert len(paper_grid()) == 65


def test_cli_decide_json():
    doc = cli_json("decide", "--case", "C2", "--human-action", "g", "--human-time", "20", "--robot-time", "60")
    assert doc["case"] == "C2" and doc["human_action"] == "g" and doc["robot_action"] == "w"
    assert doc["utilities"]["g"] == pytest.approx(-1.333333) and doc["utilities"]["w"] == 0.0
    doc = cli_json("decide", "--case", "C3", "--human-action", "g", "--human-time", "15", "--robot-time", "45",
                   "--i1", "0.8", "--i2", "0.1")
    assert doc["robot_action"] == "w" and doc["t_C2"] == 25.0 and doc["t_C1"] == pytest.approx(34.4118)


def test_cli_replay_table3():
    doc = cli_json("replay", "--case", "C2", "--human-actions", "b,g,g", "--human-time", "20", "--robot-time", "60,20,60")
    assert doc["total_time"] == 140 and len(doc["iterations"]) == 3
    assert doc["iterations"][1] == {"human": "g", "robot": "w", "time": 40.0}
    doc = cli_json("replay", "--case", "C1", "--human-actions", "b,g,g", "--human-time", "20", "--robot-time", "60,20,60",
                   "--cubes", "2")
    assert doc["total_time"] == 160 and len(doc["iterations"]) == 2


def test_cli_tree_formats():
    text = run_cli("tree", "--case", "C1", "--human-time", "20", "--robot-time", "60")
    assert text.returncode == 0 and "(4.00, 1.33)" in text.stdout and "* robot: c  -> (-4.00, 1.33)" in text.stdout
    dot = run_cli("tree", "--case", "C2", "--format", "dot")
    assert dot.stdout.startswith("digraph") and "shape=ellipse" in dot.stdout
    doc = json.loads(run_cli("tree", "--case", "C2", "--format", "json").stdout)
    assert doc["root"]["chosen"] == "g" and doc["root"]["children"][0]["chosen"] == "w"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["decide", "--case", "C9", "--human-action", "g"], "unknown case 'C9'"),
        (["decide", "--human-action", "q"], "unknown human action 'q'"),
        (["decide", "--human-action", "g", "--human-time", "-3"], "'-3'"),
        (["decide", "--human-action", "g", "--robot-time", "fast"], "'fast'"),
        (["decide", "--human-action", "g", "--case", "C3", "--i1", "0.9", "--i2", "0.2"], "I1 + I2 must be <= 1"),
        (["decide", "--human-action", "g", "--case", "C3", "--i1", "-0.1", "--i2", "0.2"], "I1 must be a probability"),
        (["decide", "--human-action", "g", "--case", "C3"], "needs the human model"),
        (["tree", "--format", "svg"], "unknown format 'svg'"),
        (["replay", "--human-actions", "g,w", "--cubes", "5"], "ended after 2 actions"),
    ],
)
def test_cli_bad_input_one_line_exit_2(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2
    assert needle in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_checker_accepts_the_paper_task_and_names_a_users_mistakes():
    from hrcopt.core import Action, Agent, Iteration, MetricSet, WeightedReward
    from hrcopt.core.checker import check_iteration, iteration_problems

    task = AssemblyTask(FIG4)
    for metrics in (C1, C2):
        assert iteration_problems(task.iteration(), metrics) == []

    class HalfProgress:
        def task_progress(self, profile, agent):
            return 0.5 if profile.actions[agent] == "go" else 0.0

    class Broken:
        def reward(self, profile, agent, progress, iteration):
            return float("nan")

    agents = (Agent("h", "human", (Action("go", 0.0), Action("stay", 0.0))), Agent("r", "robot", (Action("go", 1.0),)))
    iteration = Iteration(agents, HalfProgress(), 1.0)
    problems = iteration_problems(iteration, MetricSet("bad", (WeightedReward(("x",), Broken()),)))
    assert any("is 0.5; expected -1, 0 or 1" in p for p in problems)
    assert any("nan" in p for p in problems)
    assert any("must last > 0 s" in p for p in problems)
    with pytest.raises(HrcoptError, match="problem"):
        check_iteration(iteration, MetricSet("bad", (WeightedReward(("x",), Broken()),)))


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

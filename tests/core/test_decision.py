"""The decision function d_{M,S} (Eq. 6) of every method M and strategy S on small games whose
answers are derived by hand: the paper's Figure 4 iteration under C1 and C2 (Sec. 5.2), the
entry game (a non-credible threat: Nash but not subgame perfect), the game of chicken (two pure
and one mixed equilibrium), a metric set under which every profile ties, and the Bellman
method (Eq. 8) on a one-cube puzzle whose value iteration is solved by hand."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from hrcopt import decision_function
from hrcopt.core import DecisionFunction, MetricSet, WeightedReward
from hrcopt.errors import InvalidGameError
from hrcopt.methods import get_method
from hrcopt.metrics import reward_rule
from hrcopt.scenario import load_scenario, parse_scenario, read_document
from hrcopt.strategies import Stackelberg

STRATEGIES = ("spe", "nash", "dominance", "pareto", "stackelberg", "mixed-nash")
#: Every method x strategy that decides a sequential iteration (SPE needs the PIEF tree).
SEQUENTIAL = [("pief", s) for s in STRATEGIES] + [("normal-form", s) for s in STRATEGIES if s != "spe"]


def pairs(solution) -> list[tuple[str, ...]]:
    return [p.actions for p in solution.alternatives]


# -- Figure 4 -----------------------------------------------------------------------------------
# Eq. 12, U = t G R / t_a (0 for a wait), with t = 80 s, t_h = (g 20, w 0, b 20) s,
# t_r = (g 60, w 0, c 60) s and G of Table 2 (the robot's g is -1 and its c +1 after a human b):
# the human's utility is 4, 0, -4 for g, w, b; the robot's 80/60 = 4/3 times its G. Under C1
# R = 1; under C2 (Eq. 13) the robot's g after a human g is R = -1 (the faster human did a good
# action), every other R = 1.
FIGURE_4 = {
    "C1": {("g", "g"): (4, 4 / 3), ("g", "w"): (4, 0), ("g", "c"): (4, -4 / 3),
           ("w", "g"): (0, 4 / 3), ("w", "w"): (0, 0), ("w", "c"): (0, -4 / 3),
           ("b", "g"): (-4, -4 / 3), ("b", "w"): (-4, 0), ("b", "c"): (-4, 4 / 3)},
}
FIGURE_4["C2"] = {**FIGURE_4["C1"], ("g", "g"): (4, -4 / 3)}
#: The robot's best response to each human action (Sec. 5.2): C1 g -> g, w -> g, b -> c; C2 g -> w.
REACTIONS = {"C1": {"g": "g", "w": "g", "b": "c"}, "C2": {"g": "w", "w": "g", "b": "c"}}


def figure_4(case: str, human_decides: bool = True):
    """The shipped assembly scenario of ``case`` as one iteration; ``human_decides``: the human
    is an agent of the game (else the chance node of its behaviour, Sec. 5.4.1)."""
    doc = read_document(f"assembly_{case.lower()}")
    doc.pop("task")
    if human_decides:
        doc.pop("behaviour")
    return parse_scenario(doc, f"figure4-{case}.toml")


@pytest.mark.parametrize("method, strategy", SEQUENTIAL)
@pytest.mark.parametrize("case", ["C1", "C2"])
def test_the_robots_reaction_in_figure_4(case, method, strategy):
    """Given the human's action, every strategy is the robot's best response (Eq. 9)."""
    s = figure_4(case)
    d = decision_function(method, strategy)
    for human, robot in REACTIONS[case].items():
        solution = d.decide(s.iteration(), s.metric_set(case), {"human": human})
        assert solution.profile.as_dict() == {"human": human, "robot": robot}
        assert solution.utilities == pytest.approx(FIGURE_4[case][(human, robot)])
        assert pairs(solution) == [(human, robot)]


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_the_whole_figure_4_iteration(case):
    """Backward induction: the robot reacts as above, so the human's g is worth 4 > 0 > -4 and
    is played; under C2 the robot then waits (Figure 4's equilibrium)."""
    s = figure_4(case)
    spe = decision_function("pief", "spe").decide(s.iteration(), s.metric_set(case))
    robot = REACTIONS[case]["g"]
    assert spe.profile.actions == ("g", robot) and spe.utilities == pytest.approx(FIGURE_4[case][("g", robot)])
    assert dict(spe.plan) == {(): "g", **{(h,): r for h, r in REACTIONS[case].items()}}
    # The human's g strictly dominates (4 > 0 > -4 whatever the robot does): every strategy agrees.
    for method, strategy in SEQUENTIAL:
        assert decision_function(method, strategy).decide(s.iteration(), s.metric_set(case)).profile.actions == ("g", robot)


def test_pareto_in_the_normal_form_of_figure_4_under_c2():
    """Of the nine C2 outcomes, only (4, 0) and (0, 4/3) are not Pareto-dominated."""
    s = figure_4("C2")
    solution = decision_function("normal-form", "pareto").decide(s.iteration(), s.metric_set("C2"))
    assert pairs(solution) == [("g", "w"), ("w", "g")]
    assert [FIGURE_4["C2"][p] for p in pairs(solution)] == [(4, 0), (0, 4 / 3)]


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_a_stochastic_human_is_a_chance_node(case):
    """With the human's behaviour P = (0.6, 0.3, 0.1) the root of the tree is a lottery: no
    profile, the utilities are expectations under the robot's reactions."""
    s = figure_4(case, human_decides=False)
    solution = decision_function("pief", "spe").decide(s.iteration(), s.metric_set(case))
    p = {"g": 0.6, "w": 0.3, "b": 0.1}
    expected = [sum(p[h] * FIGURE_4[case][(h, r)][k] for h, r in REACTIONS[case].items()) for k in (0, 1)]
    assert solution.profile is None and solution.utilities == pytest.approx(expected)
    assert expected == pytest.approx([2.0, 4 / 3] if case == "C1" else [2.0, 0.4 * 4 / 3])


# -- the entry game -----------------------------------------------------------------------------
# t = 20 s, every action 10 s, R = 1, so U = 2 G. The human enters (G = 1, or -1 if the robot
# fights) or stays out (G = 0); the robot accommodates (G = 1) or fights (G = -1 after an entry,
# 0 otherwise). Outcomes: (enter, accommodate) (2, 2), (enter, fight) (-2, -2),
# (out, fight) (0, 0), (out, accommodate) (0, 2).
ENTRY = '''
[scenario]
name = "entry"
order = "sequential"
iteration_time = 20
method = "pief"
strategy = "spe"
metrics = "plain"

[metric_sets.plain]
terms = []

[[agents]]
name = "human"
kind = "human"
actions = [
  { name = "enter", duration = 10, progress = 1, progress_cases = [
      { value = -1, when = [{ left = "a(robot)", op = "==", right = "fight" }] } ] },
  { name = "out", duration = 10, progress = 0 },
]

[[agents]]
name = "robot"
kind = "robot"
actions = [
  { name = "fight", duration = 10, progress = 0, progress_cases = [
      { value = -1, when = [{ left = "a(human)", op = "==", right = "enter" }] } ] },
  { name = "accommodate", duration = 10, progress = 1 },
]
'''


def entry():
    s = parse_scenario(tomllib.loads(ENTRY), "entry.toml")
    return s.iteration(), s.metric_set()


@pytest.mark.parametrize("method, strategy", SEQUENTIAL)
def test_the_entry_game_ends_in_entry_and_accommodation(method, strategy):
    """Accommodating is the robot's best response to an entry (2 > -2) and to staying out
    (2 > 0), so the human enters (2 > 0): the subgame-perfect outcome, the only Nash outcome of
    the simultaneous form, the only Pareto optimum, the Stackelberg outcome with the human
    leading; backward induction is iterated conditional dominance."""
    iteration, metrics = entry()
    solution = decision_function(method, strategy).decide(iteration, metrics)
    assert solution.profile.actions == ("enter", "accommodate") and solution.utilities == pytest.approx((2, 2))


def test_the_threat_to_fight_is_a_nash_equilibrium_that_is_not_subgame_perfect():
    """In the induced normal form the robot's plan "fight an entry, accommodate otherwise"
    keeps the human out (0 > -2) and is a best response to it: a Nash equilibrium resting on a
    threat the robot would not carry out. So are its mixtures fighting an entry with
    probability >= 1/2 (the human is indifferent at 1/2). The subgame-perfect strategy (the
    paper's Nash equilibrium of a tree, Sec. 4.2) rules the threat out."""
    iteration, metrics = entry()
    mixed = decision_function("pief", "mixed-nash").decide(iteration, metrics)
    assert pairs(mixed) == [("enter", "accommodate"), ("out", "accommodate")]
    equilibria = {(eq.probabilities[0], eq.probabilities[1], eq.utilities) for eq in mixed.mixed}
    # robot plans: (after enter, after out) = (f, f), (f, a), (a, f), (a, a)
    assert equilibria == {((1.0, 0.0), (0.0, 0.0, 1.0, 0.0), (2.0, 2.0)), ((1.0, 0.0), (0.0, 0.0, 0.0, 1.0), (2.0, 2.0)),
                          ((0.0, 1.0), (0.0, 1.0, 0.0, 0.0), (0.0, 2.0)), ((0.0, 1.0), (0.0, 0.5, 0.0, 0.5), (0.0, 2.0))}
    spe = decision_function("pief", "spe").decide(iteration, metrics)
    assert pairs(spe) == [("enter", "accommodate")] and dict(spe.plan) == {(): "enter", ("enter",): "accommodate",
                                                                             ("out",): "accommodate"}


def test_a_robot_leading_may_commit_to_the_threat():
    """With the robot as Stackelberg leader, committing to fight an entry keeps the human out
    and is worth 2 to the robot, as much as accommodating everything: both are optimal, the
    commitment (first in plan order) chosen."""
    iteration, metrics = entry()
    solution = DecisionFunction(get_method("pief"), Stackelberg("robot")).decide(iteration, metrics)
    assert solution.profile.actions == ("out", "accommodate") and solution.utilities == pytest.approx((0, 2))
    assert set(pairs(solution)) == {("out", "accommodate"), ("enter", "accommodate")}


# -- chicken ------------------------------------------------------------------------------------
def test_chicken_in_normal_form():
    """The shipped simultaneous handover: t = 30 s, the human takes in 10 s (U = 3), the robot in
    20 s (U = 1.5), both taking collide (G = -1: -3, -1.5), holding is 0. Two pure equilibria
    (one takes, the other holds) and a mixed one (each takes with probability 1/2, worth 0); no
    action is strictly dominated; the two equilibria are the Pareto optima; the human leading
    takes."""
    s = load_scenario("simultaneous_handover")
    iteration, metrics = s.iteration(), s.metric_set()
    solve = {name: decision_function("normal-form", name).decide(iteration, metrics) for name in STRATEGIES if name != "spe"}
    assert pairs(solve["nash"]) == pairs(solve["pareto"]) == pairs(solve["mixed-nash"]) == [("take", "hold"), ("hold", "take")]
    assert solve["nash"].profile.actions == ("take", "hold") and solve["nash"].utilities == pytest.approx((3, 0))
    assert [(eq.probabilities, eq.utilities) for eq in solve["mixed-nash"].mixed][2] == (((0.5, 0.5), (0.5, 0.5)), (0.0, 0.0))
    assert pairs(solve["dominance"]) == [("take", "take"), ("take", "hold"), ("hold", "take"), ("hold", "hold")]
    assert pairs(solve["stackelberg"]) == [("take", "hold")] and solve["stackelberg"].utilities == pytest.approx((3, 0))
    with pytest.raises(InvalidGameError, match="needs agents acting in sequence; this iteration is 'simultaneous' "
                                               r"\(use the 'normal-form' method\)"):
        decision_function("pief", "nash").decide(iteration, metrics)
    with pytest.raises(InvalidGameError, match=r"the subgame-perfect strategy needs a game tree \(method 'pief'\)"):
        decision_function("normal-form", "spe").decide(iteration, metrics)


# -- ties ---------------------------------------------------------------------------------------
INDIFFERENT = MetricSet("indifferent", (WeightedReward(("time_to_completion",), reward_rule("constant", value=0.0)),))


@pytest.mark.parametrize("method, strategy", [(m, s) for m, s in SEQUENTIAL if s != "mixed-nash"])
def test_when_every_profile_ties_the_first_in_action_order_is_chosen(method, strategy):
    """R = 0 makes every utility 0 (Eq. 12): every profile is an equilibrium, undominated and
    Pareto optimal; the chosen one is the first in the agents' action order, the alternatives
    list every optimal profile (Stackelberg: the follower's tie broken by order, for each of the
    leader's actions)."""
    s = figure_4("C1")
    d = decision_function(method, strategy)
    whole, after_b = d.decide(s.iteration(), INDIFFERENT), d.decide(s.iteration(), INDIFFERENT, {"human": "b"})
    assert whole.profile.actions == ("g", "g") and whole.utilities == pytest.approx((0, 0))
    assert after_b.profile.actions == ("b", "g")
    if strategy == "stackelberg":
        assert pairs(whole) == [("g", "g"), ("w", "g"), ("b", "g")] and pairs(after_b) == [("b", "g")]
    else:
        assert pairs(whole) == list(FIGURE_4["C1"]) and pairs(after_b) == [("b", "g"), ("b", "w"), ("b", "c")]


@pytest.mark.parametrize("method, strategy", [(m, s) for m, s in SEQUENTIAL if s != "mixed-nash"])
def test_a_tie_goes_by_the_declared_rule_and_only_to_feasible_actions(method, strategy):
    """With every utility 0 the robot's action after a human b is the tie-break rule's: the
    first listed (g), the shortest (w, 0 s, before g and c of 60 s), the first named; and only
    a feasible action is ever chosen (Eq. 3: the state's legal actions), whatever the rule."""
    s = figure_4("C1")
    chosen = {}
    for rule in ("first", "prefer-wait", ("c", "w"), "random"):
        d = decision_function(method, strategy, tie_break=rule)
        chosen[rule] = d.decide(s.iteration(), INDIFFERENT, {"human": "b"}).profile["robot"]
        only_c = d.decide(s.iteration(), INDIFFERENT, {"human": "b"}, {"robot": ("c",)})
        assert only_c.profile.actions == ("b", "c") and pairs(only_c) == [("b", "c")], rule
        assert d != decision_function(method, strategy) or rule == "first"
    assert (chosen["first"], chosen["prefer-wait"], chosen[("c", "w")]) == ("g", "w", "c")
    # random: drawn from tie_seed and the situation, not from the order the actions are listed in
    again = decision_function(method, strategy, tie_break="random")
    assert again.decide(s.iteration(), INDIFFERENT, {"human": "b"}).profile["robot"] == chosen["random"]


def test_a_tie_break_rule_names_a_known_rule_or_actions():
    from hrcopt.core.decision import TieBreak

    with pytest.raises(InvalidGameError, match="tie_break: expected first, prefer-wait, random or a list of action names"):
        TieBreak("last")
    with pytest.raises(InvalidGameError, match="list of distinct action names"):
        TieBreak(("w", "w"))
    with pytest.raises(InvalidGameError, match=r"tie_break seed: expected an integer >= 0, got -1"):
        TieBreak("random", -1)  # numpy's generator refuses it: before, the first tie raised its ValueError
    assert TieBreak(["w", "g"]).label == "[w, g]" and TieBreak().label == "first"


def test_a_random_tie_is_drawn_from_the_seed_and_the_situation_not_the_listed_order():
    """``random``: each seed draws an order of the feasible actions; over 20 seeds the robot's
    tie after a human b (g, w, c all U = 0) falls on each of them; the order the task lists its
    actions in plays no part, and the same seed and situation always draw the same order."""
    from hrcopt.core.decision import TieBreak

    robot = figure_4("C1").iteration().agents[1]
    orders = [TieBreak("random", seed).order(robot, ("g", "w", "c"), (("human", "b"),)) for seed in range(20)]
    assert all(sorted(o) == ["c", "g", "w"] for o in orders)
    assert {o[0] for o in orders} == {"g", "w", "c"}
    for seed, order in enumerate(orders):
        assert TieBreak("random", seed).order(robot, ("c", "w", "g"), (("human", "b"),)) == order
    chosen = {decision_function("pief", "spe", tie_break=TieBreak("random", seed)).decide(
        figure_4("C1").iteration(), INDIFFERENT, {"human": "b"}).profile["robot"] for seed in range(20)}
    assert chosen == {"g", "w", "c"}


# -- the Bellman method (Eq. 8) -----------------------------------------------------------------
# One cube, P(g, w, b) = (0.6, 0.3, 0.1), the robot's g and c 60 s, the human's g and b 20 s,
# the cost the time to completion. A human g completes the task; a human b must be corrected
# (c, 60 s: immediate correction) and the state is the start again. After a human w the robot's
# g completes in 60 s, its w costs nothing and starts again. With the robot waiting,
# V = 0.6 * 20 + 0.3 * V + 0.1 * (80 + V), V = 20 / 0.6 = 100/3 s < 60 s: waiting is optimal
# (placing, V = (12 + 18 + 8) / 0.9 = 42.2 s, is worse). Each leaf is worth -(its time + V of
# the state it leads to) to both agents.
V = 100 / 3
BELLMAN = {"w": {"g": -60.0, "w": -V, "c": -(60.0 + V)}, "b": {"c": -(80.0 + V)}}


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_the_bellman_method_on_a_one_cube_puzzle(strategy):
    s = load_scenario("assembly_c2").with_units(1)
    iteration, metrics = s.task.initial_state().iteration(), s.metric_set("C2")
    d = decision_function("bellman", strategy)
    after_w = d.decide(iteration, metrics, {"human": "w"})
    assert after_w.profile.actions == ("w", "w") and after_w.utilities == pytest.approx((-V, -V))
    after_b = d.decide(iteration, metrics, {"human": "b"})
    assert after_b.profile.actions == ("b", "c") and after_b.utilities == pytest.approx((-(80 + V),) * 2)
    for human, leaves in BELLMAN.items():
        for robot, value in leaves.items():
            assert d.decide(iteration, metrics, {"human": human, "robot": robot}).utilities == pytest.approx((value, value))
    # The human's g ends the task: the robot does not act, so its three actions tie at -20 s.
    after_g = d.decide(iteration, metrics, {"human": "g"})
    assert after_g.utilities == pytest.approx((-20.0, -20.0)) and after_g.profile.actions == ("g", "g")


def test_the_bellman_method_needs_a_task_state():
    s = figure_4("C2")
    bellman = decision_function("bellman", "spe")
    with pytest.raises(InvalidGameError, match="plans over the whole task: give an iteration played in a task state"):
        bellman.decide(dataclasses.replace(s.iteration(), state=None), s.metric_set("C2"), {"human": "w"})
    with pytest.raises(InvalidGameError, match=r"needs the task of the state \(State.task\)"):
        bellman.decide(s.iteration(), s.metric_set("C2"), {"human": "w"})  # a one-iteration scenario has no task

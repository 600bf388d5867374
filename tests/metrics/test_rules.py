"""Eq. 15 (:class:`hrcopt.metrics.rules.TimePerUnit`) against its definition written out:
t_C = sum_p P(p) T(p, r(p)) / sum_p P(p) N_c(p, r(p)) over the observed agents' combinations;
Eq. 13 over every profile at once against Eq. 13 profile by profile."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.core.utility import ProfileTable, QuantityContext
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.humans.model import ActionDistribution
from hrcopt.metrics import TimePerUnit, get_metric_set
from hrcopt.metrics.rules import ConstantReward, FasterAgentYields
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations
from hrcopt.tasks.decisions import PAPER_DECISION, FrameworkRobot


def _by_definition(iteration, metrics, observed: list[str], behaviour: dict[str, dict[str, float]]) -> float:
    """Eq. 15 summed by hand: every combination of the observed agents' actions, the
    decision after it (d_{M,S} under ``metrics``), its time (the durations' sum) and its
    units."""
    bare = iteration.without_behaviour()
    time = units = 0.0
    for combo in itertools.product(*(iteration.agent(a).action_names for a in observed)):
        p = math.prod(behaviour[a].get(x, 0.0) for a, x in zip(observed, combo))
        if p == 0:
            continue
        profile = PAPER_DECISION.decide(bare, metrics, dict(zip(observed, combo))).profile
        moves = [bare.agents[i].action(x) for i, x in enumerate(profile.actions)]
        time += p * sum(m.duration for m in moves)
        units += p * sum(m.units for m in moves)
    return round(time / units, 4)


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_two_observed_humans_weigh_every_pair_of_their_actions(case):
    """The team task (two humans, then the robot): nine pairs, each weighed by the product of
    the two humans' probabilities, which differ."""
    team = AssemblyTeamTask()
    metrics = get_metric_set(case, team)
    behaviour = {"human1": {"g": 0.5, "w": 0.3, "b": 0.2}, "human2": {"g": 0.2, "w": 0.6, "b": 0.2}}
    robot = FrameworkRobot(get_metric_set("C3", team), PAPER_DECISION,
                           {name: ActionDistribution(p) for name, p in behaviour.items()})
    state = team.initial_state()
    iteration = state.iteration().with_behaviour(behaviour)
    expected = _by_definition(iteration, metrics, ["human1", "human2"], behaviour)
    assert robot.iteration(state).quantities[f"t_{case}"] == expected
    # a second human model gets its own weights (the decisions after each pair are shared)
    other = {"human1": {"g": 0.9, "w": 0.05, "b": 0.05}, "human2": {"g": 0.1, "w": 0.1, "b": 0.8}}
    again = FrameworkRobot(get_metric_set("C3", team), PAPER_DECISION,
                           {name: ActionDistribution(p) for name, p in other.items()})
    assert again.iteration(state).quantities[f"t_{case}"] == _by_definition(
        state.iteration().with_behaviour(other), metrics, ["human1", "human2"], other)
    assert again.iteration(state).quantities[f"t_{case}"] != expected


def test_one_observed_human_matches_the_definition_and_a_human_who_never_acts_is_skipped():
    """The paper's puzzle (Table 3's durations): one observed human; with I1 = 1 the b and w
    combinations weigh nothing and are not decided."""
    task = AssemblyTask(Durations((20, 0, 20), (60, 20, 60)))
    state = task.initial_state()
    for model in (HumanModel(0.6, 0.2), HumanModel(1.0, 0.0)):
        behaviour = {"human": dict(model.probabilities)}
        iteration = state.iteration().with_behaviour(behaviour)
        for case in ("C1", "C2"):
            got = FrameworkRobot(get_metric_set("C3"), PAPER_DECISION, {"human": model}).iteration(state).quantities
            assert got[f"t_{case}"] == _by_definition(iteration, get_metric_set(case), ["human"], behaviour)


def test_a_robot_that_observes_no_one_or_an_unmodelled_agent_is_refused():
    task = AssemblyTask()
    iteration = task.iteration()
    quantity = TimePerUnit("t_C1", get_metric_set("C1"))
    with pytest.raises(InvalidGameError, match=r"quantity 't_C1' \(Eq. 15\) averages over the actions the robot observes; "
                                               r"agent 'human' observes none"):
        quantity.evaluate(QuantityContext(iteration, 0, PAPER_DECISION))
    with pytest.raises(InvalidGameError, match=r"weighs the actions of 'human' by their probabilities: give its behaviour"):
        quantity.evaluate(QuantityContext(iteration, 1, PAPER_DECISION))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([0.0, 1.0, 2.0, 2.5, 5.0]), min_size=9, max_size=9))
def test_eq_13_over_every_profile_at_once_is_eq_13_profile_by_profile(times):
    """FasterAgentYields.rewards (all profiles at once) gives R of Eq. 13 as reward does profile
    by profile, on the team task (two humans and a robot: 27 profiles), durations tied often
    (t < t is no faster) and the waits of 0 s included."""
    good = lambda k: times[k] or 1.0  # noqa: E731 - g, b and c last more than 0 s
    task = AssemblyTeamTask(Durations((good(0), times[1], good(2)), (good(6), times[7], good(8))),
                            human_durations=((good(0), times[1], good(2)), (good(3), times[4], good(5))))
    iteration = task.iteration()
    table = ProfileTable.of(iteration)
    rule = FasterAgentYields()
    at_once = rule.rewards(table, table.durations_in(iteration), iteration)
    one_by_one = [[rule.reward(p, i, g, iteration) for i in range(3)] for p, g in zip(table.profiles, table.progress)]
    assert at_once.tolist() == one_by_one
    assert {-1.0, 1.0} >= set(at_once.ravel().tolist())
    # from the durations alone (the compiled Eq. 7 of a subgame's leaves), over every block of profiles
    flat = [t for agent in iteration.agents for t in agent.durations]
    for profiles in (range(27), range(9, 18), range(4, 5)):
        assert rule.duration_rewards(table, profiles)(flat) == [r for p in profiles for r in one_by_one[p]]
    assert ConstantReward(2).duration_rewards(table, range(3))(flat) == [2.0] * 9


class Turned(FasterAgentYields):
    def reward(self, profile, agent, progress, iteration):
        return -super().reward(profile, agent, progress, iteration)


def test_rules_not_known_to_read_the_durations_only_are_not_compiled():
    """A subclass with a reward of its own, a constant that is not a plain number: asked as they are."""
    from decimal import Decimal

    table = ProfileTable.of(AssemblyTask().iteration())
    assert Turned().duration_rewards(table, range(9)) is None
    assert ConstantReward(Decimal("0.5")).duration_rewards(table, range(9)) is None

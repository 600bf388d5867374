"""The generic Monte Carlo engine: its vectorised games equal the readable per-game reference
(the core turn loop) game by game on the same streams, for any finite task, and its means agree
with the exact evaluator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrcopt.errors import InvalidGameError
from hrcopt.humans import ActionDistribution
from hrcopt.tasks.assembly import HumanModel
from hrcopt.methods.tabular import tabulate
from hrcopt.metrics import C1, C2
from hrcopt.sim.engine import UniformStream, as_generator, paired_games, play_games, reference_games
from hrcopt.sim.exact import evaluate
from hrcopt.tasks.assembly import AssemblyTask, AssemblyTeamTask, Durations
from hrcopt.tasks.decisions import FrameworkRobot


def _same_games(task, robots, humans, games, seed):  # noqa: ANN001
    table = tabulate(task)
    p = table.chance_probabilities(lambda s, a: humans[a.name].action_probabilities(s, a))
    vectorised = paired_games(table, p, [table.policy_from(r) for r in robots], games, seed,
                              ("number_of_human_errors", "effort"))
    reference = reference_games(task, robots, humans, games, seed)
    for played, records in zip(vectorised, reference):
        assert played.time.tolist() == pytest.approx([r.time for r in records])
        assert played.actions.tolist() == [sum(1 for m in r.moves if m.kind == "human") for r in records]
        errors = [sum(1 for m in r.moves if m.kind == "human" and m.progress < 0) for r in records]
        assert played.errors.tolist() == errors
        assert played.measures["number_of_human_errors"].tolist() == errors
    return vectorised


def test_vectorised_games_equal_the_reference_on_the_puzzle():
    d = Durations.from_ratio(3).with_passes(human=15)
    task = AssemblyTask(d, 4)
    _same_games(task, [FrameworkRobot(C1), FrameworkRobot(C2)], {"human": HumanModel(0.4, 0.3)}, 300, 9)


def test_vectorised_games_equal_the_reference_on_the_real_puzzle():
    """No error on the last slot: both draw the human from theta renormalised over g and w there."""
    task = AssemblyTask(Durations.from_ratio(3), 3, last_slot_errors=False)
    played = _same_games(task, [FrameworkRobot(C1), FrameworkRobot(C2)], {"human": HumanModel(0.3, 0.2)}, 300, 5)
    table = tabulate(task)
    p = table.chance_probabilities(lambda s, a: HumanModel(0.3, 0.2).action_probabilities(s, a))
    exact = evaluate(table, p, table.policy_from(FrameworkRobot(C2))).mean
    assert abs(played[1].time.mean() - exact) < 3 * played[1].time.std() / math.sqrt(300)


def test_vectorised_games_equal_the_reference_with_two_humans():
    # C2 yields after (g, b) (Eq. 13): the wrong cube may stay, so corrections are deferred
    task = AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), cubes=3, correction="deferred")
    humans = {"human1": HumanModel(0.5, 0.3), "human2": ActionDistribution({"g": 0.2, "w": 0.5, "b": 0.3})}
    played = _same_games(task, [FrameworkRobot(C1), FrameworkRobot(C2)], humans, 200, 4)
    assert all(g.actions.max() >= 2 for g in played)  # two human actions per iteration


def test_the_streams_are_the_same_whoever_reads_first():
    a = UniformStream(5, as_generator(3))
    b = UniformStream(5, as_generator(3))
    late = a.take(np.array([2]), np.array([130]))
    b.take(np.arange(5), np.zeros(5, dtype=np.int64))
    assert b.take(np.array([2]), np.array([130])) == late


def test_means_agree_with_the_exact_evaluator():
    task = AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), cubes=4, correction="deferred")
    humans = {"human1": HumanModel(0.5, 0.3), "human2": HumanModel(0.4, 0.2)}
    table = tabulate(task)
    p = table.chance_probabilities(lambda s, a: humans[a.name].action_probabilities(s, a))
    for robot in (FrameworkRobot(C1), FrameworkRobot(C2)):
        policy = table.policy_from(robot)
        exact = evaluate(table, p, policy, ("number_of_human_errors",))
        games = play_games(table, p, policy, UniformStream(20_000, as_generator(1)), ("number_of_human_errors",))
        assert abs(games.mean - exact.mean) <= 4.5 * exact.std / math.sqrt(20_000)
        errors = games.measures["number_of_human_errors"]
        assert abs(errors.mean() - exact.measures["number_of_human_errors"]) <= 4.5 * errors.std() / math.sqrt(20_000) + 1e-9


def test_a_policy_that_never_completes_is_refused():
    task = AssemblyTask(Durations(), 3)
    table = tabulate(task)
    p = table.chance_probabilities(HumanModel(0.0, 1.0).action_probabilities)
    lazy = np.zeros(table.n_nodes, dtype=np.int64)
    lazy[table.decisions] = [table.legal[n].index("w") if "w" in table.legal[n] else 0 for n in table.decisions]
    with pytest.raises(InvalidGameError, match="never completes"):
        paired_games(table, p, [lazy], 10)

"""More than two agents: two humans and a robot in sequence, decided by the same d_{M,S}
(backward induction on the 27-leaf tree)."""

from __future__ import annotations

import itertools
import tomllib

import pytest

from hrcopt.core import UtilityFunction
from hrcopt.errors import InvalidGameError, UnknownActionError
from hrcopt.humans import HumanModel
from hrcopt.methods.extensive import Decision
from hrcopt.scenario import SCENARIO_DIR, parse_scenario
from hrcopt.strategies import SubgamePerfect
from hrcopt.tasks.assembly import PAPER_DECISION
from hrcopt.tasks.assembly_team import TeamConstraint, TeamTask, replay_team, team_robot

PAIRS = list(itertools.product("gwb", repeat=2))


def test_the_tree_is_larger_and_built_by_the_same_method():
    robot = team_robot("C1")
    assert robot.decision is PAPER_DECISION
    tree = robot.game
    assert tree.agents == ("human1", "human2", "robot")
    assert len(tree.Z) == 27 and len(tree.H) == 1 + 3 + 9
    assert {tree.rho(h.history) for h in tree.H} == {"human1", "human2", "robot"}


def test_team_constraint_reduces_to_table2_with_one_human():
    from hrcopt.core import ActionProfile
    from hrcopt.tasks.assembly import AssemblyConstraint

    for h, r in itertools.product("gwb", "gwc"):
        p = ActionProfile(("human", "robot"), (h, r))
        assert TeamConstraint().task_progress(p, 1) == AssemblyConstraint().task_progress(p, 1)
        assert TeamConstraint().task_progress(p, 0) == AssemblyConstraint().task_progress(p, 0)


def test_c1_team_reactions():
    """C1 (R = 1): correct whenever some human erred, else place a cube."""
    reactions = team_robot("C1").reactions
    assert reactions == {pair: ("c" if "b" in pair else "g") for pair in PAIRS}


def test_c2_team_reactions_follow_eq13():
    """C2 (Eq. 13): the slower robot yields whenever a faster agent did a good action (G = 1),
    even a correction is penalised then; with no good human action it behaves as C1."""
    reactions = team_robot("C2").reactions
    for pair in PAIRS:
        expected = "w" if "g" in pair else ("c" if "b" in pair else "g")
        assert reactions[pair] == expected, pair
    # the utilities behind (g, b) -> w, by Eq. 12 with t = 100, t_r = 60
    robot = team_robot("C2")
    it = robot.task.iteration()
    u = {r: UtilityFunction().action_utilities(it, robot.case, ("g", "b", r))[2] for r in "gwc"}
    assert u == {"g": pytest.approx(-100 / 60), "w": 0.0, "c": pytest.approx(-100 / 60)}


def test_whole_tree_spe_with_humans_as_agents_and_as_chance():
    robot = team_robot("C1")
    solution = SubgamePerfect().solve(robot.game)
    assert solution.profile.actions == ("g", "g", "g")
    assert solution.utilities == pytest.approx((5.0, 5.0, 100 / 60))
    chance = robot.decision.game(robot.task.iteration({"human1": HumanModel(0.5, 0.3), "human2": HumanModel(0.2, 0.2)}), robot.case)
    assert isinstance(chance.root, Decision) and chance.root.is_chance
    plan = SubgamePerfect().solve(chance).plan
    for pair in PAIRS:
        assert plan[pair] == robot.reactions[pair]


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_team_scenario_file_equals_builtin(case):
    doc = tomllib.loads((SCENARIO_DIR / "assembly_team.toml").read_text())
    doc["scenario"]["metrics"] = case
    scenario = parse_scenario(doc, "assembly_team")
    robot = team_robot(case)
    f_u = UtilityFunction()
    for given, solution in scenario.decisions():
        pair = (given["human1"], given["human2"])
        assert solution.profile["robot"] == robot.reactions[pair]
        for r in "gwc":
            assert f_u.action_utilities(scenario.iteration(), scenario.metric_set(), pair + (r,)) == \
                f_u.action_utilities(robot.task.iteration(), robot.case, pair + (r,))


def test_replay_team():
    robot = team_robot("C1")
    rows = replay_team(robot, [("b", "g"), ("g", "g")], cubes=3)
    # turn 1: b, g, robot corrects (20 + 20 + 60); turn 2: g, g -> 3 cubes, done before the robot
    assert [(r.humans, r.robot, r.time) for r in rows] == [(("b", "g"), "c", 100.0), (("g", "g"), None, 40.0)]
    with pytest.raises(InvalidGameError, match="cubes placed"):
        replay_team(robot, [("w", "w")], cubes=5)
    with pytest.raises(UnknownActionError):
        replay_team(robot, [("x", "g")], cubes=2)
    with pytest.raises(InvalidGameError):
        TeamTask(((20, 0, 20),))


def test_team_against_gambit():
    pytest.importorskip("pygambit", reason="pygambit is the Gambit cross-check")
    from tests.test_gambit import gambit_subgame_regret

    assert gambit_subgame_regret(team_robot("C2").game) == pytest.approx(0, abs=1e-9)

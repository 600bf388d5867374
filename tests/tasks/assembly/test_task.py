"""The assembly task as a task of the core protocol: the board's dynamics, the legal actions of
the correction rules, and more than two agents (two humans and a robot in sequence, decided by
the same d_{M,S}: backward induction on the 27-leaf tree)."""

from __future__ import annotations

import itertools
import tomllib

import pytest

from hrcopt.core import ActionProfile, UtilityFunction, by_agent, play_task, replay
from hrcopt.errors import InvalidGameError, UnknownActionError, UnknownNameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.methods.extensive import Decision
from hrcopt.methods.tabular import tabulate
from hrcopt.metrics import C1, C2
from hrcopt.scenario import SCENARIO_DIR, parse_scenario
from hrcopt.strategies import SubgamePerfect
from hrcopt.tasks.assembly import AssemblyConstraint, AssemblyTask, AssemblyTeamTask, Board, Durations
from hrcopt.tasks.decisions import PAPER_DECISION, FrameworkRobot

PAIRS = list(itertools.product("gwb", repeat=2))
TEAM = AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), cubes=3)
DEFERRED_TEAM = AssemblyTeamTask(Durations((20, 0, 20), (60, 0, 60)), cubes=3, correction="deferred")  # every action legal


def team_reactions(metrics, task=None) -> dict[tuple[str, str], str]:  # noqa: ANN001
    robot = FrameworkRobot(metrics)
    board = (task or TEAM).initial_state()
    return {pair: robot.solution(board, {"human1": pair[0], "human2": pair[1]}).profile["robot"] for pair in PAIRS}


def test_board_dynamics_of_one_iteration():
    """A human g places a cube, b leaves a wrong cube that takes a place; the robot's c removes
    the wrong cube (or, with none, a good one: Table 2's regression); the puzzle is complete
    with every cube placed and no wrong one."""
    task = AssemblyTask(Durations(), cubes=2, correction="deferred")
    b = task.initial_state()
    assert b.apply(0, "g") == Board(task, 1, False)
    assert b.apply(0, "b") == Board(task, 0, True)
    assert Board(task, 1, True).apply(0, "g") == Board(task, 1, True)  # no free place for a good cube
    assert Board(task, 1, True).apply(1, "c") == Board(task, 1, False)
    assert Board(task, 1, False).apply(1, "c") == Board(task, 0, False)
    assert Board(task, 1, False).apply(1, "g").complete and not Board(task, 1, True).complete
    with pytest.raises(UnknownActionError):
        b.apply(0, "c")


def test_immediate_correction_leaves_only_c_after_an_error():
    immediate = AssemblyTask(Durations(), cubes=3)
    deferred = AssemblyTask(Durations(), cubes=3, correction="deferred")
    assert Board(immediate, 0, True).legal_actions(1) == ("c",)
    assert Board(deferred, 0, True).legal_actions(1) == ("g", "w", "c")
    assert Board(immediate, 0, True).legal_actions(0) == ("g", "w", "b")
    # states at an iteration's start: never a wrong cube with immediate corrections
    assert all(not s.wrong for s in tabulate(immediate).states)
    assert any(s.wrong for s in tabulate(deferred).states)
    with pytest.raises(UnknownNameError, match="correction rule 'later'"):
        AssemblyTask(Durations(), 3, "later")


def test_without_last_slot_errors_the_human_facing_one_empty_slot_places_or_passes():
    """The real puzzle (Sec. 5.3): one empty slot and one free cube, which can go only to its own
    slot; the paper's simulation model (Sec. 5.4, the default) keeps b on every turn."""
    real = AssemblyTask(Durations(), cubes=3, correction="deferred", last_slot_errors=False)
    paper = AssemblyTask(Durations(), cubes=3, correction="deferred")
    assert Board(real, 2).legal_actions(0) == ("g", "w")
    assert Board(paper, 2).legal_actions(0) == ("g", "w", "b")
    assert Board(real, 1).legal_actions(0) == ("g", "w", "b")
    assert Board(real, 2).legal_actions(1) == ("g", "w", "c")
    assert Board(real, 1, True).legal_actions(0) == ("g", "w", "b")  # a wrong cube: the rule is about a free board
    assert real != paper and len(tabulate(real).legal) < len(tabulate(paper).legal)
    with pytest.raises(InvalidGameError, match="last_slot_errors must be true or false, got 'no'"):
        AssemblyTask(Durations(), 3, last_slot_errors="no")


def test_the_turn_loop_ends_the_iteration_when_the_human_completes_the_puzzle():
    """Sec. 5.4: a human g that places the last cube ends the game at once."""
    task = AssemblyTask(Durations((20, 0, 20), (60, 20, 60)), cubes=2)
    played = play_task(task, by_agent({"human": replay({"human": "bgg"}), "robot": FrameworkRobot(C2)}))
    assert [it.actions for it in played.record.iterations] == [("b", "c"), ("g", "w"), ("g",)]
    assert played.time == 140.0  # Table 3
    assert [m.progress for m in played.record.moves] == [-1, 1, 1, 0, 1]  # Table 2


def test_the_tree_is_larger_and_built_by_the_same_method():
    tree = PAPER_DECISION.game(TEAM.iteration(), C1)
    assert tree.agents == ("human1", "human2", "robot")
    assert len(tree.Z) == 27 and len(tree.H) == 1 + 3 + 9
    assert {tree.rho(h.history) for h in tree.H} == {"human1", "human2", "robot"}


def test_the_team_constraint_is_table2_with_one_human():
    constraint = AssemblyConstraint()
    expected = {("g", "g"): 1, ("g", "w"): 0, ("g", "c"): -1, ("w", "g"): 1, ("w", "c"): -1, ("b", "g"): -1, ("b", "c"): 1}
    for (h, r), g in expected.items():
        assert constraint.task_progress(ActionProfile(("human", "robot"), (h, r)), 1) == g
    assert constraint.task_progress(ActionProfile(("human1", "human2", "robot"), ("g", "b", "c")), 2) == 1


def test_c1_team_reactions():
    """C1 (R = 1): correct whenever some human erred, else place a cube."""
    assert team_reactions(C1) == {pair: ("c" if "b" in pair else "g") for pair in PAIRS}


def test_c2_team_reactions_follow_eq13():
    """C2 (Eq. 13): the slower robot yields whenever a faster agent did a good action (G = 1),
    even a correction is penalised then; with no good human action it behaves as C1."""
    reactions = team_reactions(C2, DEFERRED_TEAM)  # every action legal: the choice is Eq. 13's
    for pair in PAIRS:
        expected = "w" if "g" in pair else ("c" if "b" in pair else "g")
        assert reactions[pair] == expected, pair
    # with immediate correction a wrong cube leaves the robot c alone: d_{M,S} decides over the legal actions
    immediate = team_reactions(C2)
    assert immediate == {pair: "c" if "b" in pair else reactions[pair] for pair in PAIRS}
    it = TEAM.iteration()
    u = {r: UtilityFunction().action_utilities(it, C2, ("g", "b", r))[2] for r in "gwc"}
    assert u == {"g": pytest.approx(-100 / 60), "w": 0.0, "c": pytest.approx(-100 / 60)}


def test_whole_tree_spe_with_humans_as_agents_and_as_chance():
    solution = SubgamePerfect().solve(PAPER_DECISION.game(TEAM.iteration(), C1))
    assert solution.profile.actions == ("g", "g", "g")
    assert solution.utilities == pytest.approx((5.0, 5.0, 100 / 60))
    behaviour = {"human1": HumanModel(0.5, 0.3).probabilities, "human2": HumanModel(0.2, 0.2).probabilities}
    chance = PAPER_DECISION.game(TEAM.iteration().with_behaviour(behaviour), C1)
    assert isinstance(chance.root, Decision) and chance.root.is_chance
    plan = SubgamePerfect().solve(chance).plan
    reactions = team_reactions(C1)
    for pair in PAIRS:
        assert plan[pair] == reactions[pair]


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_team_scenario_file_equals_builtin(case):
    doc = tomllib.loads((SCENARIO_DIR / "assembly_team.toml").read_text())
    doc["scenario"]["metrics"] = case
    scenario = parse_scenario(doc, "assembly_team")
    metrics = {"C1": C1, "C2": C2}[case]
    reactions = team_reactions(metrics, DEFERRED_TEAM)  # the file has no [task.legal]: corrections may wait
    f_u = UtilityFunction()
    for given, solution in scenario.decisions():
        pair = (given["human1"], given["human2"])
        assert solution.profile["robot"] == reactions[pair]
        for r in "gwc":
            assert f_u.action_utilities(scenario.iteration(), scenario.metric_set(), pair + (r,)) == \
                f_u.action_utilities(TEAM.iteration(), metrics, pair + (r,))


def test_team_replay_stops_when_the_puzzle_is_complete():
    robot = FrameworkRobot(C1)
    played = play_task(TEAM, by_agent({"human1": replay({"human1": "bg"}), "human2": replay({"human2": "gg"}), "robot": robot}))
    # turn 1: b, g, robot corrects (20 + 20 + 60); turn 2: g, g -> 3 cubes, done before the robot
    assert [(it.actions, it.time) for it in played.record.iterations] == [(("b", "g", "c"), 100.0), (("g", "g"), 40.0)]
    with pytest.raises(InvalidGameError, match="ran out"):
        play_task(TEAM, by_agent({"human1": replay({"human1": "w"}), "human2": replay({"human2": "w"}), "robot": robot}))
    with pytest.raises(InvalidGameError):
        AssemblyTeamTask(human_durations=((20, 0, 20),))


def test_team_against_gambit():
    pytest.importorskip("pygambit", reason="pygambit is the Gambit cross-check")
    from tests.interop.test_gambit import gambit_subgame_regret

    assert gambit_subgame_regret(PAPER_DECISION.game(TEAM.iteration(), C2)) == pytest.approx(0, abs=1e-9)


def test_a_task_keeps_one_empty_board_and_one_iteration_of_it():
    # what the iteration memoises (Eq. 7's utility table) then serves every robot of the task;
    # an equal task has an equal board and iteration, and a task crosses a process (pickled,
    # as to a Dask worker) with them
    import pickle

    from hrcopt.tasks.assembly import robot

    task = AssemblyTask(Durations((20, 0, 20), (60, 0, 60)), 4)
    assert task.initial_state() is task.initial_state() and task.iteration() is task.iteration()
    assert task.iteration().state is task.initial_state() and task.initial_state() == Board(task)
    other = AssemblyTask(Durations((20, 0, 20), (60, 0, 60)), 4)
    assert other.iteration() == task.iteration() and other.initial_state() == task.initial_state()
    copy = pickle.loads(pickle.dumps(task))
    assert copy == task and copy.iteration() == task.iteration()
    # Figure 4 (t_h = 20 s, t_r = 60 s): C2 answers g with w, C1 with g, for robot after robot
    for _ in range(3):
        assert robot("C2", task.durations, HumanModel(0.5, 0.3)).decide("g").robot_action == "w"
        assert robot("C1", task.durations, HumanModel(0.2, 0.3)).decide("g").robot_action == "g"


@pytest.mark.parametrize("make", [
    lambda k: AssemblyTask(Durations((20 + k, 0, 20 + k), (60 - k / 100, 0, 60))),
    lambda k: AssemblyTeamTask(Durations((20, 0, 20), (60 + k, 0, 60 + k)), human_durations=((10 + k, 0, 10), (30, 1, 30))),
])
def test_an_iteration_for_new_durations_is_the_one_built_for_them_and_shares_its_types_shape(make):
    from hrcopt.core import Iteration

    first = make(0).iteration()
    for k in range(1, 1100):  # more tasks than the shared iterations' cache holds
        task = make(k)
        task.iteration()
    derived = task.iteration()
    built = Iteration(task._make_agents(), AssemblyConstraint(("robot",)), sum(a.duration_of("g") for a in task._make_agents()))
    assert derived.shape is first.shape and derived.without_quantities() == built.with_state(None)
    assert derived.iteration_time == sum(a.action("g").duration for a in task.agents)  # t of Eq. 12 (Figure 4: 20 + 60 s)
    assert UtilityFunction().utility_table(derived, C2) == UtilityFunction().utility_table(built, C2)

"""The task protocol (:mod:`hrcopt.core.task`). Its state codec (:class:`~hrcopt.core.task.StateCodec`):
every task's states written as plain JSON and read back equal, over every state legal play
reaches; a document that is not one of the task's states refused with the key, the value and
what was expected. Its turn loop (:class:`~hrcopt.core.task.Turn`, ``play_task``): who acts and
sees what, the legal actions, the moves recorded with their durations, G (Table 2) and units,
a sequential iteration ending as soon as the task is complete."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrcopt.core import StateCodec, Turn, by_agent, play_task, read_state, replay, write_state
from hrcopt.errors import InvalidGameError, InvalidStateError, UnknownActionError
from hrcopt.methods.tabular import tabulate
from hrcopt.scenario import load_scenario
from hrcopt.tasks import get_task

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


def reached(task) -> list:
    """Every state legal play reaches: those an iteration starts from and the final ones."""
    table = tabulate(task)
    ends = [table.turns[n].state for n in table.leaves if table.next_state[n] == table.done]
    return list(dict.fromkeys((*table.states, *ends)))


TASKS = {
    "assembly": lambda: get_task("assembly"),
    "assembly deferred": lambda: get_task("assembly", correction="deferred", cubes=3),
    "assembly-team": lambda: get_task("assembly-team", cubes=3),
    "handover": lambda: load_scenario(EXAMPLES / "handover.toml").task,
    "assembly_c3": lambda: load_scenario("assembly_c3").task,
}


@pytest.mark.parametrize("name", TASKS)
def test_every_reachable_state_reads_back_equal_from_its_json(name):
    task = TASKS[name]()
    assert isinstance(task, StateCodec)
    states = reached(task)
    assert len(states) > 2
    for state in states:
        document = write_state(task, state)
        text = json.dumps(document)  # plain JSON: numbers, booleans, names
        again = read_state(task, json.loads(text))
        assert again == state and write_state(task, again) == document
        assert again.complete == state.complete and again.legal_actions(len(task.agents) - 1) == state.legal_actions(len(task.agents) - 1)
    assert len({json.dumps(write_state(task, s), sort_keys=True) for s in states}) == len(states)  # distinct states, distinct JSON


def test_a_key_left_out_takes_its_value_in_the_initial_state():
    handover = TASKS["handover"]()
    assert read_state(handover, {}) == handover.initial_state()
    assert read_state(handover, {"tool_ready": True}) == handover.state(0, ["tool_ready"])
    assembly = get_task("assembly")
    assert read_state(assembly, {"placed": 2}) == assembly.board(2)


@pytest.mark.parametrize("name, document, message", [
    ("handover", {"done": 0, "tool": True}, 'unknown key "tool" in a state of task \'handover\'; expected done, tool_ready, misaligned'),
    ("handover", {"done": 4}, "done must be an integer in 0..3, got 4"),
    ("handover", {"done": -1}, "done must be an integer in 0..3, got -1"),
    ("handover", {"done": True}, "done must be an integer in 0..3, got true"),
    ("handover", {"done": 1.0}, "done must be an integer in 0..3, got 1.0"),
    ("handover", {"misaligned": 1}, "misaligned must be true or false, got 1"),
    ("handover", {"done": 1, "misaligned": True}, 'state {"done": 1, "tool_ready": false, "misaligned": true} of task '
                                                  "'handover' is not reached by legal play"),
    ("handover", [1, 2], "is a JSON object with names as keys, got [1, 2]"),
    ("assembly", {"placed": 5}, "placed must be an integer in 0..4, got 5"),
    ("assembly", {"placed": "2"}, 'placed must be an integer in 0..4, got "2"'),
    ("assembly", {"wrong": "no"}, 'wrong must be true or false, got "no"'),
    ("assembly", {"placed": 1, "wrong": True}, 'wrong must be false with correction "immediate"'),
    ("assembly deferred", {"placed": 3, "wrong": True}, "placed must be an integer in 0..2, got 3"),  # a wrong cube takes a place
    ("assembly", {"placed": 1, "cubes": 4}, 'unknown key "cubes" in a state of task \'assembly\'; expected placed, wrong'),
])
def test_a_document_that_is_not_a_state_of_the_task_is_refused_naming_the_value(name, document, message):
    with pytest.raises(InvalidStateError) as info:
        read_state(TASKS[name](), document)
    assert message in str(info.value)


def test_the_handover_never_starts_an_iteration_with_a_misaligned_part():
    """The cobot's only legal action with a misaligned part is fix (immediate correction), so
    the flag is set and cleared within one iteration: a state an iteration starts from never has it."""
    task = TASKS["handover"]()
    states = reached(task)
    assert not any(s.flag("misaligned") for s in states)
    assert any(s.flag("tool_ready") for s in states) and any(s.complete for s in states)


def test_a_gutter_state_is_its_ball_and_the_humans_draw():
    task = get_task("gutter")
    start = task.initial_state()
    document = write_state(task, start)
    assert set(document) == {"ball_position", "ball_velocity", "tremor"}
    again = read_state(task, json.loads(json.dumps(document)))
    assert write_state(task, again) == document
    assert again.observation == start.observation and again.human_action == start.human_action  # the same iteration
    later = start.apply(0, start.human_action).apply(1, "+0deg")
    assert read_state(task, write_state(task, later)).human_action == later.human_action
    with pytest.raises(InvalidStateError, match=r"ball_position must be a number in \[-0.5, 0.5\], got 2"):
        read_state(task, {"ball_position": 2})
    with pytest.raises(InvalidStateError, match="before the human's move"):
        write_state(task, start.apply(0, start.human_action))


def test_a_task_without_the_codec_is_named():
    class Plain:
        name = "plain"

    for call in (lambda: read_state(Plain(), {}), lambda: write_state(Plain(), None)):
        with pytest.raises(InvalidGameError, match="task 'plain' does not .* JSON: expected a task with state_document and state_from"):
            call()


# -- the turn loop ------------------------------------------------------------------------------
def moves(record) -> list[tuple]:
    return [(m.agent, m.action, m.duration, m.progress, m.units) for m in record.moves]


def test_a_sequential_turn_shows_each_agent_the_actions_before_it():
    """The puzzle (Sec. 5.1, durations of Sec. 5.3): the human acts, the robot reacts seeing it."""
    task = load_scenario("assembly_c1").task
    turn = Turn.begin(task.initial_state())
    assert (turn.agent, turn.agent_name, turn.given, turn.legal_actions()) == (0, "human", {}, ("g", "w", "b"))
    turn = turn.play("g")
    assert (turn.agent, turn.agent_name, turn.given, turn.legal_actions()) == (1, "robot", {"human": "g"}, ("g", "w", "c"))
    turn = turn.play("w")
    assert turn.over and turn.agent is None and turn.legal_actions() == ()
    assert moves(turn.record()) == [("human", "g", 20.0, 1.0, 1.0), ("robot", "w", 0.0, 0.0, 0.0)]
    assert turn.record().time == 20.0 and write_state(task, turn.state) == {"done": 1, "wrong_cube": False}
    with pytest.raises(InvalidGameError, match="the iteration is over: no agent may act"):
        turn.play("g")
    with pytest.raises(InvalidGameError, match="the iteration is over: no agent acts"):
        turn.agent_name  # noqa: B018


def test_after_a_human_error_the_robot_may_only_correct_and_its_correction_progresses():
    """Immediate correction: with a wrong cube on the board the robot's only legal action is c;
    Table 2: the human's b regresses (G = -1), the robot's c after it progresses (G = 1)."""
    task = load_scenario("assembly_c1").task
    start = task.initial_state()
    turn = Turn.begin(start).play("b")
    assert turn.legal_actions() == ("c",) and write_state(task, turn.state) == {"done": 0, "wrong_cube": True}
    with pytest.raises(UnknownActionError, match="robot 'robot' cannot play 'g' now; legal actions: c"):
        turn.play("g")
    done = turn.play("c")
    assert moves(done.record()) == [("human", "b", 20.0, -1.0, 0.0), ("robot", "c", 60.0, 1.0, 0.0)]
    assert done.record().time == 80.0 and done.state == start


def test_a_sequential_iteration_ends_when_the_task_is_complete():
    """The human placing the last cube completes the puzzle: the robot does not act."""
    task = load_scenario("assembly_c1").task
    turn = Turn.begin(task.state(3)).play("g")
    assert turn.over and turn.state.complete and moves(turn.record()) == [("human", "g", 20.0, 1.0, 1.0)]
    with pytest.raises(InvalidGameError, match="the task is complete: no iteration is played from this state"):
        Turn.begin(turn.state)


def test_in_a_simultaneous_turn_nobody_sees_the_others_move_and_the_state_changes_once():
    """The gutter (Sec. 3): the human's and the robot's angles are chosen at once."""
    start = get_task("gutter").initial_state()
    turn = Turn.begin(start)
    turn = turn.play(turn.legal_actions()[0])
    assert turn.agent_name == "robot" and turn.given == {} and turn.state == start  # nothing applied yet
    assert "+0deg" in turn.legal_actions()
    turn = turn.play("+0deg")
    assert turn.over and turn.state != start and turn.record().order == "simultaneous"
    assert turn.state == start.apply(0, start.human_action).apply(1, "+0deg")


def test_play_task_replays_a_recorded_game_to_completion():
    """Human b, g, w, g, g against robot c, w, g, w on the 4-cube puzzle: 80 + 20 + 60 + 20 + 20 s;
    the last iteration is the human's last cube alone."""
    task = load_scenario("assembly_c1").task
    recorded = replay({"human": ["b", "g", "w", "g", "g"], "robot": ["c", "w", "g", "w"]})
    played = play_task(task, recorded)
    assert [it.actions for it in played.record.iterations] == [("b", "c"), ("g", "w"), ("w", "g"), ("g", "w"), ("g",)]
    assert played.time == 200.0 and played.state.complete
    assert sum(m.units for m in played.record.moves) == 4


def test_the_turn_loop_refuses_what_cannot_be_played():
    task = load_scenario("assembly_c1").task
    with pytest.raises(InvalidGameError, match="the recorded actions of 'human' ran out before the task was complete"):
        play_task(task, replay({"human": ["g"], "robot": ["w"]}))
    with pytest.raises(InvalidGameError, match="no chooser for agent 'robot'; given for human"):
        play_task(task, by_agent({"human": lambda turn: "w"}))
    waiting = by_agent({"human": lambda turn: "w", "robot": lambda turn: "w"})
    with pytest.raises(InvalidGameError, match="the task was not complete after 5 iterations"):
        play_task(task, waiting, max_iterations=5)

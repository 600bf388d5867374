"""What the human did, from the task's state seen after it: the task's own dynamics say which
action it was; a state two actions give is ambiguous, never guessed; a key or a value the task's
states do not have is refused naming it."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrcopt.robot.loop import RobotLoopError
from hrcopt.robot.sources import JsonSource, actions_giving
from hrcopt.scenario import load_scenario, parse_scenario

HANDOVER = Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml"


def test_the_action_is_the_one_whose_effect_is_the_state_seen():
    task = load_scenario(HANDOVER).task
    start = task.state(1, ["tool_ready"])
    found, gives = actions_giving(task, start, 0, {"done": 3, "tool_ready": True, "misaligned": False})
    assert found == ("fasten",)  # with the tool in hand, the worker fastens two parts at a time
    assert gives["drop"] == {"done": 1, "tool_ready": True, "misaligned": True}
    assert gives["wait"] == task.state_document(start)
    # a key left out has its value in the first state: here, no tool in hand, which no action gives
    assert actions_giving(task, start, 0, {"done": 3})[0] == ()


def test_a_state_two_actions_give_is_ambiguous_and_the_source_asks_which():
    import tomllib

    document = tomllib.loads(HANDOVER.read_text())
    worker = document["agents"][0]
    worker["actions"].append({"name": "look", "duration": 2, "progress": 0})  # no effect on the state, as wait
    document["behaviour"]["worker"] = {"fasten": 0.6, "wait": 0.15, "look": 0.1, "drop": 0.15}
    task = parse_scenario(document, "look.toml").task
    found, _ = actions_giving(task, task.initial_state(), 0, {"done": 0})
    assert found == ("wait", "look")


@pytest.mark.parametrize("seen, message", [
    ({"parts": 1}, "unknown key 'parts' in a state of task 'handover'; expected done, tool_ready, misaligned"),
    ({"tool_ready": 1}, "tool_ready must be true or false in a state of task 'handover', got 1"),
    ({"done": True}, "done must be a number in a state of task 'handover', got true"),
])
def test_a_state_the_task_does_not_have_is_refused_naming_the_key(seen, message):
    task = load_scenario(HANDOVER).task
    with pytest.raises(RobotLoopError, match=message):
        actions_giving(task, task.initial_state(), 0, seen)


def test_a_file_that_cannot_be_read_is_one_error(tmp_path):
    with pytest.raises(RobotLoopError, match="cannot read the JSON lines .*missing.jsonl"):
        JsonSource.open(str(tmp_path / "missing.jsonl"))
    (tmp_path / "w.jsonl").write_text('{"action": "fasten"}\n')
    source = JsonSource.open(str(tmp_path / "w.jsonl"))
    assert source.name == str(tmp_path / "w.jsonl")
    source.close()
    assert source.stream.closed

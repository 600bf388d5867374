"""A robot's policy over a whole task as a table (hrcopt.sim.policy), on the tutorial's handover
line: checked against tabulate's policy, a loop by hand and a value iteration by hand, and read
back in as a robot with the original robot's values."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.scenario import load_scenario
from hrcopt.sim.exact import evaluate
from tests.scenario.test_tutorial import HANDOVER, by_hand_exact, by_hand_optimum, fast


def _state(row):
    return (row.state["done"], row.state["tool_ready"])


def test_the_policy_of_the_fast_cobot_is_tabulates_and_its_ties_are_valued_exactly():
    line = load_scenario(HANDOVER)
    table = line.policy_table("fast")
    assert np.array_equal(table.policy, line.task.table.policy_from(line.robot("fast", line.models())))
    assert len(table.rows) == len(line.task.table.decisions) == 15  # a fasten that completes the line ends it
    for row in table.rows:
        assert row.agent == "cobot" and row.action == fast(_state(row), row.observed["worker"])
    # Eq. 12 with t = 35: help 35/25 = 1.4 (after a fasten R = -1: Eq. 13), fix 35/15, wait and hand_tool 0
    first = table.rows[0]
    assert first.observed == {"worker": "fasten"} and first.values == pytest.approx({"help": -1.4, "wait": 0.0, "hand_tool": 0.0})
    ties = {(_state(r), r.observed["worker"]): r.tie for r in table.ties}
    assert set(ties) == {((0, False), "fasten"), ((1, False), "fasten")}  # with the tool in hand, hand_tool is not legal
    for (state, worker), tie in ties.items():
        assert tie["rule"] == "first"

        def taking(s, w, a, at=state):
            return a if (s, w) == (at, "fasten") else fast(s, w)

        for action, value in tie["branches"].items():
            assert value == pytest.approx(by_hand_exact(lambda s, w, a=action: taking(s, w, a))[0], abs=1e-9)
    assert ties[((0, False), "fasten")]["branches"]["hand_tool"] == pytest.approx(51.3267, abs=1e-4)


def test_the_optimal_policy_values_every_action_as_a_value_iteration_by_hand():
    line = load_scenario(HANDOVER)
    table = line.policy_table("optimal")
    _, q = by_hand_optimum()
    for row in table.rows:
        for action, cost in row.values.items():
            assert cost == pytest.approx(q[(_state(row), row.observed["worker"], action)], abs=1e-6)
    (tie,) = table.ties  # after a wait in the first state: the tool now or at the next iteration
    assert _state(tie) == (0, False) and tie.observed == {"worker": "wait"}
    assert tie.tie["branches"] == pytest.approx({"wait": 38.5, "hand_tool": 38.5})


@pytest.mark.parametrize("robot", ["fast", "plain", "optimal"])
def test_a_policy_read_back_is_the_robot_it_was(robot):
    line = load_scenario(HANDOVER)
    original = line.policy_table(robot)
    document = json.loads(json.dumps(original.document()))  # through JSON, as hrcopt policy --json writes it
    again = line.read_policy(document)
    assert np.array_equal(again.policy, original.policy) and again.rows == original.rows
    p = line.chance_probabilities()
    assert evaluate(line.task.table, p, again.policy).mean == evaluate(line.task.table, p, original.policy).mean
    assert line.evaluate([again])[again.name].mean == evaluate(line.task.table, p, original.policy).mean
    start = line.task.initial_state()
    from hrcopt.core import Turn

    assert again(Turn.begin(start).play("fasten")) == original.rows[0].action


def test_a_policy_that_misses_a_decision_or_plays_an_illegal_action_is_refused():
    line = load_scenario(HANDOVER)
    document = line.policy_table("fast").document()
    short = {**document, "decisions": document["decisions"][1:]}
    with pytest.raises(HrcoptError, match=r"expected a decision for every decision of the task; none for state .* \(1 missing\)"):
        line.read_policy(short)
    bad = json.loads(json.dumps(document))
    bad["decisions"][2]["action"] = "help"  # after a drop only fix is legal
    with pytest.raises(HrcoptError, match=r"decisions\[2\]\.action: expected an action legal there \(fix\), got 'help'"):
        line.read_policy(bad)


def test_the_csv_rows_are_one_per_decision_with_the_tied_branches():
    table = load_scenario(HANDOVER).policy_table("fast")
    rows = table.csv_rows()
    assert list(rows[0]) == ["done", "tool_ready", "misaligned", "observed", "agent", "action", "utility_help",
                             "utility_wait", "utility_hand_tool", "utility_fix", "tie"]
    assert rows[0]["observed"] == "worker=fasten" and rows[0]["action"] == "wait" and rows[0]["utility_fix"] == ""
    assert rows[0]["tie"].startswith("first: wait=56.47") and ";hand_tool=51.32" in rows[0]["tie"]

"""The metric catalogue (Table 1 / Table S1): measures on played games (Table 3's scenario),
the posture metric of the gutter example (Sec. 3), and weights that change the robot's choice
(Eq. 7)."""

from __future__ import annotations

import copy
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrcopt.core import Action, Agent, GameRecord, Iteration, IterationRecord, MetricSet, Move, UtilityFunction, WeightedReward
from hrcopt.core import by_agent, play_task, replay
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.metrics import (
    CATALOGUE,
    POSTURE,
    REWARD_RULES,
    TASK_TYPES,
    ComfortRange,
    get_metric,
    measure_all,
    metrics_for,
    posture_discomfort,
    reward_rule,
)
from hrcopt.scenario import SCENARIO_DIR, load_scenario, parse_scenario
from hrcopt.tasks.assembly import AssemblyTask, Durations, robot

TABLE3 = Durations((20, 0, 20), (60, 20, 60))  # Sec. 5.3: Nao's wait takes 20 s


def table3_record(case: str) -> GameRecord:
    """The moves of Table 3's session (b, g, g of puzzle two) as the turn loop records them."""
    task = AssemblyTask(TABLE3, 2)
    return play_task(task, by_agent({"human": replay({"human": "bgg"}), "robot": robot(case, TABLE3).framework})).record


def test_catalogue_covers_table_s1():
    labels = {m.label for m in CATALOGUE.values()}
    for label in ("Failure rate", "Accuracy", "Ergonomy or posture", "Time to completion", "Rapidity", "Velocity",
                  "Fluency", "Effectiveness", "Number of errors", "Time delivery", "Time request",
                  "Number of human errors", "Number of robot errors", "Trust", "Number of actions", "Cognitive load",
                  "Positional accuracy", "Positional repeatability", "Dexterity", "Effort or force",
                  "Persuasiveness", "Engagement in social characteristics", "Compliance", "Self-awareness", "Autonomy"):
        assert label in labels
    for m in CATALOGUE.values():
        assert m.definition and m.task_types and set(m.task_types) <= set(TASK_TYPES)
    measurable = {m.name for m in CATALOGUE.values() if m.measurable}
    assert measurable == {"time_to_completion", "number_of_human_errors", "number_of_robot_errors", "number_of_actions",
                          "human_idle_time", "effort", "posture"}
    assert POSTURE in metrics_for("manipulation")
    assert get_metric("posture") is POSTURE


def test_unknown_and_unmeasurable():
    with pytest.raises(UnknownNameError, match="unknown metric 'speed'; expected one of"):
        get_metric("speed")
    with pytest.raises(InvalidGameError, match="trust.*human in the loop"):
        get_metric("trust")(GameRecord(()))
    with pytest.raises(UnknownNameError, match="task type"):
        metrics_for("cooking")


def test_table3_measures():
    """Table 3, scenario b, g, g of puzzle two: 160 s under C1, 140 s under C2."""
    c1, c2 = measure_all(table3_record("C1")), measure_all(table3_record("C2"))
    assert c1["time_to_completion"] == 160 and c2["time_to_completion"] == 140
    assert c1["number_of_human_errors"] == c2["number_of_human_errors"] == 1
    assert c1["number_of_robot_errors"] == c2["number_of_robot_errors"] == 0
    assert c1["number_of_actions"] == 4 and c2["number_of_actions"] == 4  # b, c, g, g (a wait is no action)
    assert c1["effort"] == 2 and c2["effort"] == 3  # under C2 the human places both cubes: faster, more effort
    # idle: C1 (80-20) + (80-20) = 120; C2 60 + (40-20) + 0 = 80
    assert c1["human_idle_time"] == 120 and c2["human_idle_time"] == 80
    assert c1["posture"] == 0.0


def test_robot_error_and_simultaneous_time():
    rec = GameRecord((IterationRecord((Move("h", "human", "g", 10, 1), Move("r", "robot", "c", 30, -1)), "simultaneous"),))
    assert get_metric("time_to_completion")(rec) == 30
    assert get_metric("number_of_robot_errors")(rec) == 1
    assert get_metric("human_idle_time")(rec) == 20


@pytest.mark.parametrize("angle, d", [(0, 0), (20, 0), (-20, 0), (25, 0.5), (-25, 0.5), (30, 1), (45, 1), (-90, 1)])
def test_posture_discomfort_iso_zones(angle, d):
    """Sec. 3: outside [-20, 20] degrees it gets painful; [-30, 30] bounds the gutter."""
    assert posture_discomfort(angle) == pytest.approx(d)


@given(st.floats(-90, 90), st.floats(-90, 90))
def test_posture_is_monotone_away_from_comfort(a, b):
    if abs(a) <= abs(b) and (a >= 0) == (b >= 0):
        assert posture_discomfort(a) <= posture_discomfort(b)
    assert 0.0 <= posture_discomfort(a) <= 1.0


def test_posture_metric_and_rule():
    rec = GameRecord((IterationRecord((Move("human", "human", "tilt", 1, 1, value=25.0), Move("robot", "robot", "x", 1, 1))),
                      IterationRecord((Move("human", "human", "-10", 1, 1),))))
    assert POSTURE(rec) == pytest.approx(0.25)
    rule = reward_rule("posture-comfort", angles={"steep": 30.0})
    human = Agent("human", "human", (Action("steep", 1), Action("0", 1)))
    bot = Agent("robot", "robot", (Action("0", 1),))
    it = Iteration((human, bot), _AlwaysProgress(), 2.0)
    assert rule.reward(it.profile(("steep", "0")), 1, (1, 1), it) == -1.0
    assert rule.reward(it.profile(("0", "0")), 1, (1, 1), it) == 1.0
    with pytest.raises(InvalidGameError):
        ComfortRange(10, 0)


class _AlwaysProgress:
    def task_progress(self, profile, agent):
        return 1.0


def test_reward_rule_catalogue():
    assert {"constant", "faster-agent-yields", "expected-time", "posture-comfort"} <= set(REWARD_RULES)
    with pytest.raises(UnknownNameError):
        reward_rule("nope")
    with pytest.raises(InvalidGameError, match="no parameter"):
        reward_rule("constant", bogus=1)


def _weights_doc() -> dict:
    return tomllib.loads((SCENARIO_DIR / "weights_example.toml").read_text())


def test_changing_only_weights_changes_the_robots_choice():
    """Eq. 7: R = eps_time R_time + eps_effort R_effort. After a human g the robot's g has
    U = (eps_effort - eps_time) t / t_r: it waits when eps_time > eps_effort, helps otherwise."""
    doc = _weights_doc()
    waits = parse_scenario(doc, "weights").decide({"human": "g"})
    assert waits.profile["robot"] == "w"
    swapped = copy.deepcopy(doc)
    terms = swapped["metric_sets"]["time_and_effort"]["terms"]
    terms[0]["weight"], terms[1]["weight"] = 0.5, 1.0
    assert [a == b for a, b in zip(doc["agents"], swapped["agents"])] == [True, True]  # the task is unchanged
    s = parse_scenario(swapped, "weights-swapped")
    helps = s.decide({"human": "g"})
    assert helps.profile["robot"] == "g"
    u = UtilityFunction().action_utilities(s.iteration(), s.metric_set(), ("g", "g"))[1]
    assert u == pytest.approx((1.0 - 0.5) * 80 / 60)
    # the other reactions do not depend on these weights
    assert [x.profile["robot"] for _, x in s.decisions()][1:] == ["g", "c"]


@given(st.floats(0, 1), st.floats(0, 1))
def test_weights_threshold(eps_time, eps_effort):
    doc = _weights_doc()
    terms = doc["metric_sets"]["time_and_effort"]["terms"]
    terms[0]["weight"], terms[1]["weight"] = eps_time, eps_effort
    choice = parse_scenario(doc, "w").decide({"human": "g"}).profile["robot"]
    if eps_effort > eps_time + 1e-12:
        assert choice == "g"
    elif eps_effort < eps_time - 1e-12:
        assert choice == "w"


def test_metric_set_is_weighted_sum():
    class Two:
        def reward(self, profile, agent, progress, iteration):
            return 2.0

    it = load_scenario("assembly_c1").iteration()
    ms = MetricSet("m", (WeightedReward(("time_to_completion",), Two(), 0.25), WeightedReward(("effort",), Two(), 0.5)))
    assert ms.reward(it.profile(("g", "g")), 1, (1, 1), it) == pytest.approx(1.5)

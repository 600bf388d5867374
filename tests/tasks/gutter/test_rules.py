"""The gutter's constraint {G} and rewards {R} (Sec. 3) through the core's one metric protocol,
``reward(profile, agent, progress, iteration)``: the iteration of a state carries the outcome
of every action profile, and each rule reads its own profile's."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.core import MetricSet, UtilityFunction, WeightedReward
from hrcopt.core.checker import iteration_problems
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.metrics import C1, C3, get_metric
from hrcopt.tasks.gutter import (
    TIME_AND_POSTURE,
    TIME_ONLY,
    AngleConstraint,
    BallCentring,
    Grip,
    GutterPhysics,
    HumanComfort,
    StepOutcome,
    angle_name,
    get_metric_set,
    outcome_key,
    outside,
    parse_angle,
    robot_reward,
)

from .conftest import TASK, assert_refused_naming


def iteration_with(ball: float = 0.2, posture: float = 15.0, human: float = 5.0):
    """An iteration in which every robot angle leads to the same outcome (to isolate a rule)."""
    same = tuple(StepOutcome(ball, 0.0, posture) for _ in TASK.robot_angles)
    return TASK.iteration_at(0.2, 0.0, human, same)


def profile(iteration, robot: str):
    return iteration.profile((iteration.agents[0].action_names[0], robot))


@settings(max_examples=200, deadline=None)
@given(st.floats(-90.0, 90.0, allow_nan=False))
def test_an_angle_name_reads_back_to_the_same_angle(angle):
    name = angle_name(angle)
    assert name.endswith("deg") and name[0] in "+-"
    assert parse_angle(name) == angle


def test_angle_names_of_round_angles_are_short():
    assert [angle_name(a) for a in (-40.0, 0.0, 20.0, 7.5)] == ["-40deg", "+0deg", "+20deg", "+7.5deg"]
    with pytest.raises(InvalidGameError, match="'fast'"):
        parse_angle("fast")


def test_outside_counts_degrees_beyond_the_range():
    assert outside(25.0, -20.0, 20.0) == 5.0 and outside(-32.5, -20.0, 20.0) == 12.5 and outside(3.0, -20.0, 20.0) == 0.0
    assert np.array_equal(outside(np.array([25.0, 3.0, -21.0]), -20.0, 20.0), [5.0, 0.0, 1.0])


def test_angle_constraint_penalises_only_outside_30_degrees():
    g = AngleConstraint()
    assert g.violation(30.0) == 0 and g.violation(-30.0) == 0 and g.violation(12.0) == 0
    assert g.violation(35.0) == pytest.approx(5.0) and g.violation(-40.0) == pytest.approx(10.0)
    it = iteration_with(posture=15.0)
    assert g.reward(profile(it, "+20deg"), 1, (1.0, 1.0), it) == 0.0
    assert g.reward(profile(it, "+40deg"), 1, (1.0, -1.0), it) == pytest.approx(-10.0)
    it = iteration_with(posture=32.0)
    assert g.reward(profile(it, "+40deg"), 1, (1.0, -1.0), it) == pytest.approx(-12.0)
    assert g.task_progress(profile(it, "+30deg"), 1) == 1.0
    assert g.task_progress(profile(it, "+40deg"), 1) == -1.0
    assert g.task_progress(profile(iteration_with(human=31.0), "+0deg"), 0) == -1.0


def test_robot_reward_includes_the_constraint_penalty():
    # the same step with the robot at 40 degrees costs exactly the penalty more than at 30
    it = iteration_with(posture=10.0)
    for m in (TIME_ONLY, TIME_AND_POSTURE):
        beyond = robot_reward(m, TASK.constraint, it, profile(it, "+40deg"))
        inside = robot_reward(m, TASK.constraint, it, profile(it, "+30deg"))
        assert beyond - inside == pytest.approx(-10.0)


def test_paper_reward_is_minus_distance_times_lambda():
    it = iteration_with(ball=-0.25, posture=19.9)
    p = profile(it, "+0deg")
    assert BallCentring(gain=3.0).reward(p, 1, (1.0, 1.0), it) == pytest.approx(-0.75)
    assert HumanComfort(gain=0.5).reward(p, 1, (1.0, 1.0), it) == 0.0
    it = iteration_with(posture=-26.0)
    assert HumanComfort(gain=0.5).reward(profile(it, "+0deg"), 1, (1.0, 1.0), it) == pytest.approx(-3.0)


def test_each_profile_is_rewarded_for_its_own_outcome():
    """A real state's iteration: for every robot angle, the core MetricSet.reward equals the
    rules' formulas on the outcome computed here with the vector physics and the grip."""
    x, v, human = -0.3, 0.2, 7.5
    it = TASK.iteration_at(x, v, human)
    assert it.order == "simultaneous" and it.agent_names == ("human", "robot")
    for angle in TASK.robot_angles:
        tilt = float(Grip(0.25).tilt(np.array([human]), np.array([angle]))[0])
        x2, _ = GutterPhysics().advance(np.array([x]), np.array([v]), tilt)
        p = profile(it, angle_name(angle))
        core = TIME_AND_POSTURE.reward(p, 1, (1.0, 1.0), it)
        assert core == pytest.approx(-2.0 * abs(x2[0]) - 0.2 * max(0.0, abs(tilt) - 20.0), abs=1e-12)
        assert it.quantity(outcome_key("human_posture", p.actions)) == pytest.approx(tilt, abs=1e-12)


def test_the_core_checker_and_utility_function_accept_a_gutter_iteration():
    it = TASK.iteration_at(0.3, -0.1, -12.0)
    assert iteration_problems(it, TIME_AND_POSTURE) == []
    utilities = UtilityFunction().utility_profile(it, TIME_ONLY)
    assert len(utilities.table) == len(TASK.robot_angles)


def test_metric_names_are_those_of_the_catalogue():
    """The gutter's metrics are named as in the catalogue of Table S1 (hrcopt.metrics)."""
    for metrics in (TIME_ONLY, TIME_AND_POSTURE):
        for name in metrics.metrics:
            assert get_metric(name).name == name
    assert TIME_AND_POSTURE.metrics == ("time_to_completion", "posture")


def test_metric_sets_by_name():
    assert get_metric_set("time") is TIME_ONLY and get_metric_set("time+posture") is TIME_AND_POSTURE
    own = MetricSet("mine", (WeightedReward(("time_to_completion",), BallCentring(1.0)),))
    assert get_metric_set(own) is own
    with pytest.raises(UnknownNameError, match="unknown gutter metric set 'C2'; expected one of time, time\\+posture"):
        get_metric_set("C2")


def test_a_metric_set_without_a_rule_is_refused():
    with pytest.raises(InvalidGameError, match="metric set 'C1' has no reward rule"):
        TASK.check_metrics(C1)
    measured_only = TIME_ONLY.with_weights(number_of_actions=1.0)
    assert TASK.check_metrics(measured_only) is measured_only


def test_a_rule_reading_a_quantity_the_gutter_lacks_is_refused_naming_it():
    """C3's rule reads t_C1 and t_C2 (Eq. 15), which the gutter's iterations do not provide:
    the reward says which, and the task's check (the core checker) refuses the set up front."""
    it = iteration_with()
    with pytest.raises(InvalidGameError, match="needs the quantity 't_C[12]'.*ball_position"):
        robot_reward(C3, TASK.constraint, it, profile(it, "+0deg"))
    with pytest.raises(InvalidGameError, match="problem\\(s\\) with metric set 'C3' on this task: .*reads t_C1, t_C2.*ball_position"):
        TASK.check_metrics(C3)


@pytest.mark.parametrize(
    "make, bad, words",
    [
        (lambda: AngleConstraint(limit=0.0), 0.0, "angle limit \\(degrees\\) must be in \\(0, 90\\]"),
        (lambda: AngleConstraint(penalty=-1.0), -1.0, "constraint penalty"),
        (lambda: BallCentring(gain=-2.0), -2.0, "lambda of the ball-centring reward"),
        (lambda: HumanComfort(comfort=95.0), 95.0, "comfort limit \\(degrees\\) must be in \\[0, 90\\]"),
        (lambda: HumanComfort(gain="x"), "x", "lambda of the posture reward .* must be a number"),
    ],
)
def test_bad_rule_parameters_raise_our_error_naming_the_value(make, bad, words):
    assert_refused_naming(make, bad, words)

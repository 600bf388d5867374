"""The gutter-and-ball task of Sec. 3: physics sanity, the constraint {G}, the Bellman optimality
of the learned values (Eq. 8), the learned behaviour, and the claim that changing the metric
set (time only -> time + posture) is the only change needed to change that behaviour."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcopt.core import MetricSet, WeightedReward
from hrcopt.errors import HrcoptError, InvalidGameError, UnknownActionError, UnknownNameError
from hrcopt.methods.bellman import policy_evaluation, q_values
from hrcopt.strategies import Dominance
from hrcopt.tasks.gutter import (
    TIME_AND_POSTURE,
    TIME_ONLY,
    AngleConstraint,
    BallCentring,
    Grip,
    GutterHuman,
    GutterPhysics,
    GutterTask,
    HumanComfort,
    StepOutcome,
    evaluate,
    get_metric_set,
    gutter_mdp,
    step_reward,
    train,
    train_q_learning,
    train_value_iteration,
)

from tests.conftest import run_cli

TASK = GutterTask()
STARTS = np.tile([-0.4, -0.3, -0.2, -0.1, 0.1, 0.2, 0.3, 0.4], 3)
positions = st.floats(-0.5, 0.5, allow_nan=False)
speeds = st.floats(-2.0, 2.0, allow_nan=False)
tilts = st.floats(-45.0, 45.0, allow_nan=False)


@pytest.fixture(scope="module")
def trained():
    """Value iteration under both metric sets, and their measured behaviour (same starts, same
    human draws)."""
    out = {}
    for metrics in (TIME_ONLY, TIME_AND_POSTURE):
        training = train_value_iteration(TASK, metrics, curve_sweeps=30)
        out[metrics.name] = (training, evaluate(training.policy, STARTS, np.random.default_rng(11)))
    return out


# --------------------------------------------------------------------------- physics


@settings(max_examples=60, deadline=None)
@given(positions)
def test_level_gutter_keeps_a_still_ball_still(x):
    x2, v2 = GutterPhysics().advance(x, 0.0, 0.0)
    assert x2 == x and v2 == 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(1.0, 30.0))
def test_tilt_accelerates_the_ball_downhill(x, tilt):
    physics = GutterPhysics()
    for sign in (1.0, -1.0):
        x2, v2 = physics.advance(x, 0.0, sign * tilt)
        assert sign * v2 > 0 and sign * (x2 - x) > 0
        # from rest, one step of x'' = (5/7) g sin(theta) - c x' gives v within friction of a*T
        a = 5 / 7 * 9.81 * math.sin(math.radians(tilt))
        assert a * physics.step * math.exp(-physics.friction * physics.step) * 0.99 <= abs(v2) <= a * physics.step * 1.0001


def test_steeper_tilt_accelerates_more():
    physics = GutterPhysics()
    v = [physics.advance(0.0, 0.0, t)[1] for t in (5.0, 10.0, 20.0, 30.0)]
    assert all(a < b for a, b in zip(v, v[1:]))


@settings(max_examples=80, deadline=None)
@given(positions, speeds, tilts)
def test_stops_hold_the_ball_in(x, v, tilt):
    physics = GutterPhysics()
    for _ in range(20):
        x, v = physics.advance(x, v, tilt)
        assert -physics.half_length <= x <= physics.half_length


def test_ball_rests_against_the_downhill_stop():
    physics = GutterPhysics()
    x, v = 0.0, 0.0
    for _ in range(40):
        x, v = physics.advance(x, v, 20.0)
    assert x == physics.half_length and v == 0.0
    x, v = physics.advance(x, v, 20.0)
    assert x == physics.half_length and v == 0.0


@settings(max_examples=60, deadline=None)
@given(positions, speeds, tilts)
def test_scalar_and_vector_physics_agree(x, v, tilt):
    physics = GutterPhysics(restitution=0.3)
    xs, vs = physics.advance(np.array([x, 0.0]), np.array([v, 0.0]), tilt)
    x1, v1 = physics.advance(x, v, tilt)
    assert xs[0] == pytest.approx(x1, abs=1e-12) and vs[0] == pytest.approx(v1, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(tilts, tilts, st.floats(0.0, 1.0))
def test_grip_tilt_is_between_the_two_angles(human, robot, share):
    tilt = float(Grip(share).tilt(human, robot))
    assert min(human, robot) - 1e-9 <= tilt <= max(human, robot) + 1e-9
    assert float(Grip(0.0).tilt(human, robot)) == robot


def test_human_tremor_quadrature_has_the_right_moments():
    offsets, weights = GutterHuman(noise=4.0).quadrature()
    assert weights.sum() == pytest.approx(1.0)
    assert np.dot(weights, offsets) == pytest.approx(0.0, abs=1e-12)
    assert np.dot(weights, offsets**2) == pytest.approx(16.0)
    assert np.dot(weights, offsets**4) == pytest.approx(3 * 4.0**4)  # Gaussian kurtosis


def test_transition_model_keeps_the_mean_of_the_physics(trained):
    """Bilinear spreading reproduces linear functions: under P[a, s, :] the expected next
    position and velocity equal the physics' own, averaged over the human's tremor."""
    mdp = trained["time"][0].mdp
    grid = TASK.grid()
    xs, vs = grid.states()
    offsets, w = TASK.human.quadrature()
    rng = np.random.default_rng(0)
    for s in rng.choice(np.flatnonzero(~mdp.terminal), 60, replace=False):
        for a, angle in enumerate(TASK.robot_angles):
            human = np.clip(TASK.human.mean_angle(xs[s]) + offsets, -45, 45)
            out = TASK.step(np.full(w.size, xs[s]), np.full(w.size, vs[s]), human, angle)
            if np.any(np.abs(out.ball_velocity) > grid.max_speed):
                continue  # clipped to the grid: the mean is not kept there
            assert mdp.transitions[a, s] @ xs == pytest.approx(np.dot(w, out.ball_position), abs=1e-9)
            assert mdp.transitions[a, s] @ vs == pytest.approx(np.dot(w, out.ball_velocity), abs=1e-9)


# --------------------------------------------------------------------------- {G} and {R}


def outcome(robot: float, human_posture: float, ball: float = 0.2) -> StepOutcome:
    return StepOutcome(np.asarray(ball), np.asarray(0.0), np.asarray(0.0), np.asarray(robot), np.asarray(human_posture))


def test_angle_constraint_penalises_only_outside_30_degrees():
    g = AngleConstraint()
    assert g.violation(30.0) == 0 and g.violation(-30.0) == 0 and g.violation(12.0) == 0
    assert g.violation(35.0) == pytest.approx(5.0) and g.violation(-40.0) == pytest.approx(10.0)
    assert g.reward(outcome(20.0, 15.0)) == 0.0
    assert g.reward(outcome(40.0, 15.0)) == pytest.approx(-10.0)
    assert g.reward(outcome(40.0, 32.0)) == pytest.approx(-12.0)
    it = TASK.iteration(0.2, 0.0, 5.0)
    assert g.task_progress(it.profile(("+5deg", "+30deg")), 1) == 1.0
    assert g.task_progress(it.profile(("+5deg", "+40deg")), 1) == -1.0


def test_robot_reward_includes_the_constraint_penalty():
    # the same step with the robot at 40 degrees costs exactly the penalty more than at 30
    inside, beyond = outcome(30.0, 10.0), outcome(40.0, 10.0)
    for m in (TIME_ONLY, TIME_AND_POSTURE):
        assert step_reward(m, TASK.constraint, beyond) - step_reward(m, TASK.constraint, inside) == pytest.approx(-10.0)


def test_paper_reward_is_minus_distance_times_lambda():
    assert BallCentring(gain=3.0).step_reward(outcome(0.0, 0.0, ball=-0.25)) == pytest.approx(-0.75)
    comfort = HumanComfort(gain=0.5)
    assert comfort.step_reward(outcome(0.0, 19.9)) == 0.0
    assert comfort.step_reward(outcome(0.0, -26.0)) == pytest.approx(-3.0)


def test_core_metric_set_reward_matches_the_vector_path():
    """MetricSet.reward(profile, agent, progress, iteration) of the core API and the task's
    step_reward agree (one simultaneous iteration, Sec. 3)."""
    it = TASK.iteration(-0.3, 0.2, 7.5)
    assert it.order == "simultaneous" and it.agent_names == ("human", "robot")
    for angle in (-40.0, -20.0, 0.0, 30.0):
        profile = it.profile(("+7.5deg", f"{angle:+g}deg"))
        core = TIME_AND_POSTURE.reward(profile, 1, (1.0, 1.0), it)
        out = TASK.step(-0.3, 0.2, 7.5, angle)
        terms = sum(t.weight * t.rule.step_reward(out) for t in TIME_AND_POSTURE.terms)
        assert core == pytest.approx(float(terms))


# --------------------------------------------------------------------------- Eq. 8


def test_value_iteration_satisfies_bellman_optimality(trained):
    for training, _ in trained.values():
        mdp, v = training.mdp, training.values
        q = q_values(mdp, v)
        live = ~mdp.terminal
        # V(s) = max_a (R(s, a) + gamma sum P V(s')) on every non-terminal state (Eq. 8)
        assert np.max(np.abs(q.max(axis=0)[live] - v[live])) < 1e-8
        # the greedy policy (the dominance strategy's choice) achieves V exactly
        policy = np.argmax(q, axis=0)
        assert np.max(np.abs(policy_evaluation(mdp, policy) - v)) < 1e-6
        assert np.allclose(mdp.transitions.sum(axis=2), 1.0)


def test_value_iteration_curve_improves_and_converges(trained):
    for training, _ in trained.values():
        c = training.curve
        assert c.residual[-1] < c.residual[0] * 1e-3
        assert np.isfinite(c.returns[-1]) and c.returns[-1] >= np.nanmax(c.returns) - 1e-9


def test_dominance_picks_the_max_of_eq_8(trained):
    policy = trained["time"][0].policy
    rng = np.random.default_rng(3)
    for x, v in zip(rng.uniform(-0.5, 0.5, 40), rng.uniform(-1.5, 1.5, 40)):
        values = policy.action_values(x, v)
        assert policy.decide(x, v, Dominance()) == TASK.robot_angles[int(np.argmax(values))]


# --------------------------------------------------------------------------- learned behaviour


def test_learned_policy_centres_the_ball(trained):
    for name, (_, behaviour) in trained.items():
        assert behaviour.completed == 1.0, name
        assert behaviour.final_distance <= TASK.centre_tolerance
        assert behaviour.steps_to_centre <= 15  # 1.5 s from up to 0.4 m off-centre
        for run in behaviour.episodes:
            assert abs(run["ball_position"][-1]) <= TASK.centre_tolerance
            assert abs(run["ball_velocity"][-1]) <= TASK.still_speed


def test_learned_policy_respects_the_angle_constraint(trained):
    for _, behaviour in trained.values():
        angles = np.concatenate([r["robot_angle"] for r in behaviour.episodes])
        assert np.all(np.abs(angles) <= 30.0)  # +-40 are available but penalised, so never chosen


def test_time_plus_posture_keeps_the_human_in_comfort_more_often(trained):
    """Measured (seeded): time only puts the human outside [-20, 20] about 2/3 of the steps,
    time + posture under 1 %; the margin asserted is wide."""
    time_only = trained["time"][1]
    with_posture = trained["time+posture"][1]
    assert time_only.out_of_comfort > 0.4
    assert with_posture.out_of_comfort < 0.05
    assert time_only.out_of_comfort - with_posture.out_of_comfort > 0.35
    # the price: time only is at least as fast
    assert time_only.steps_to_centre <= with_posture.steps_to_centre


def test_changing_the_metric_set_is_the_only_change(trained):
    t, tp = trained["time"][0], trained["time+posture"][0]
    # same task, same physics: identical transitions; rewards differ by the posture term only
    assert np.array_equal(t.mdp.transitions, tp.mdp.transitions)
    posture_only = MetricSet("posture", (WeightedReward(("posture",), HumanComfort(), 1.0),))
    xs = gutter_mdp(TASK, MetricSet("only G", (WeightedReward(("none",), BallCentring(gain=0.0), 1.0),)))
    p = gutter_mdp(TASK, posture_only)
    assert np.allclose(tp.mdp.rewards - t.mdp.rewards, p.rewards - xs.rewards)
    # and the learned behaviour differs
    assert np.any(t.policy.q.argmax(axis=0)[~t.mdp.terminal] != tp.policy.q.argmax(axis=0)[~tp.mdp.terminal])


@dataclass(frozen=True)
class RobotEffort:
    """A user's own metric, unknown to the task: robot effort, -gain per degree of its angle."""

    gain: float = 0.1

    def step_reward(self, out: StepOutcome) -> np.ndarray:
        return -self.gain * np.abs(out.robot_angle)


def test_a_new_metric_is_one_object_passed_in(trained):
    effort = MetricSet("time+effort", (WeightedReward(("time_to_completion",), BallCentring(), 1.0),
                                       WeightedReward(("robot effort",), RobotEffort(), 1.0)))
    base = trained["time"][1]
    frugal = evaluate(train(TASK, effort, curve_sweeps=0).policy, STARTS, np.random.default_rng(11))
    assert frugal.metrics == "time+effort"
    mean_angle = lambda b: np.mean(np.concatenate([np.abs(r["robot_angle"]) for r in b.episodes]))  # noqa: E731
    assert mean_angle(frugal) < mean_angle(base)
    assert frugal.completed == 1.0


def test_q_learning_gets_close_to_value_iteration():
    """Q-learning by trial and error on the continuous simulation (coarser grid, to stay fast)
    against value iteration on the same grid, evaluated on the same starts and human draws."""
    grid = TASK.grid(21, 15)
    vi = train_value_iteration(TASK, TIME_ONLY, grid=grid)
    ql = train_q_learning(TASK, TIME_ONLY, episodes=1000, rng=np.random.default_rng(0), grid=grid)
    v = evaluate(vi.policy, STARTS, np.random.default_rng(5))
    q = evaluate(ql.policy, STARTS, np.random.default_rng(5))
    assert q.completed == 1.0
    assert q.mean_return >= v.mean_return - 0.35 * abs(v.mean_return)
    assert np.all(np.abs(np.concatenate([r["robot_angle"] for r in q.episodes])) <= 30.0)
    assert ql.curve.returns[-100:].mean() > ql.curve.returns[:100].mean()


# --------------------------------------------------------------------------- errors and CLI


@pytest.mark.parametrize(
    "make, error, words",
    [
        (lambda: GutterPhysics(length=-1.0), InvalidGameError, "gutter length"),
        (lambda: GutterPhysics(substeps=0), InvalidGameError, "substeps"),
        (lambda: GutterPhysics(restitution=1.5), InvalidGameError, "restitution"),
        (lambda: Grip(human_share=2.0), InvalidGameError, "human share"),
        (lambda: GutterHuman(noise=-1.0), InvalidGameError, "tremor"),
        (lambda: AngleConstraint(limit=0.0), InvalidGameError, "angle limit"),
        (lambda: GutterTask(robot_angles=()), InvalidGameError, "at least one angle"),
        (lambda: GutterTask(robot_angles=(10.0, 10.0)), InvalidGameError, "distinct"),
        (lambda: get_metric_set("speed"), UnknownNameError, "time, time\\+posture"),
        (lambda: train(TASK, "time", "sarsa"), UnknownNameError, "value-iteration, q-learning"),
        (lambda: train(TASK, "time", "q-learning"), InvalidGameError, "rng"),
        (lambda: step_reward(MetricSet("C1"), TASK.constraint, outcome(0, 0)), InvalidGameError, "at least one"),
        (lambda: TASK.iteration(0, 0, 0).profile(("+0deg", "fast")), UnknownActionError, "fast.*-40deg"),
    ],
)
def test_bad_parameters_raise_our_errors(make, error, words):
    with pytest.raises(error, match=words) as info:
        make()
    assert isinstance(info.value, HrcoptError)


def test_a_metric_without_step_reward_is_refused():
    class Opaque:
        def reward(self, profile, agent, progress, iteration):
            return 0.0

    bad = MetricSet("bad", (WeightedReward(("mystery",), Opaque(), 1.0),))
    with pytest.raises(InvalidGameError, match="step_reward"):
        step_reward(bad, TASK.constraint, outcome(0.0, 0.0))


def test_cli_gutter_train_writes_figures_and_measured_numbers(tmp_path):
    result = run_cli("gutter", "train", "--method", "q-learning", "--episodes", "100", "--metrics", "time+posture",
                     "--seed", "1", "--out", str(tmp_path), "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["method"] == "q-learning" and doc["metrics"] == "time+posture" and doc["episodes"] == 100
    assert set(doc["summary"]) == {"time", "time+posture"}
    for s in doc["summary"].values():
        assert 0.0 <= s["out_of_comfort"] <= 1.0 and s["final_distance_m"] >= 0.0
    assert doc["learning_curve"]["points"] == 100
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["gutter_behaviour_q-learning.png", "gutter_behaviour_q-learning.svg",
                            "gutter_learning_curve_q-learning_time-posture.png",
                            "gutter_learning_curve_q-learning_time-posture.svg"])
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)


@pytest.mark.parametrize("args, words", [
    (("--method", "sarsa"), "unknown method 'sarsa'"),
    (("--metrics", "speed"), "unknown gutter metric set 'speed'"),
    (("--episodes", "0"), "--episodes must be a positive integer"),
])
def test_cli_bad_parameters_print_one_line_and_exit_2(tmp_path, args, words):
    result = run_cli("gutter", "train", *args, "--out", str(tmp_path))
    assert result.returncode == 2
    assert words in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_metric_names_are_those_of_the_catalogue():
    """The gutter's metrics are named as in the catalogue of Table S1 (hrcopt.metrics)."""
    from hrcopt.metrics import get_metric

    for metrics in (TIME_ONLY, TIME_AND_POSTURE):
        for name in metrics.metrics:
            assert get_metric(name).name == name
    assert TIME_AND_POSTURE.metrics == ("time_to_completion", "posture")

"""The gutter-and-ball task of Sec. 3 (after Ghadirzadeh et al., 2016): a human and a robot each
hold one end of a gutter with a ball on it; their goal is to bring the ball to the centre.

The formalization of Sec. 3, item by item, and how this module settles each one:

* Agents (simultaneous moves): agent 1 the human, agent 2 the robot. Each step k both set an
  angle at once, neither seeing the other's current move (``Iteration(order="simultaneous")``).
* Actions {A_1}, {A_2}: angles of inclination of the gutter, continuous. The human's angle is
  drawn from a behaviour model (:class:`GutterHuman`); the robot's end-effector angle is
  continuous in the simulation and discretized to a grid of angles (:attr:`GutterTask.robot_angles`)
  for the tabular methods.
* Geometry (:class:`Grip`): the gutter is rigid and both agents grip it. The robot's end-effector
  is stiff, the human's arm compliant, so each acts like a torsional spring pulling the gutter
  toward its own angle; the gutter settles where the two torques balance,
  ``tilt = w * human_angle + (1 - w) * robot_angle`` with ``w = k_h / (k_h + k_r)`` the human's
  share of the stiffness (0.25 by default). The human's hand follows the rigid gutter, so the
  angle the human actually *holds* (their posture) is the tilt: a robot that tilts hard forces
  the human's hand out of the comfort range.
* Physics (:class:`GutterPhysics`): the ball (a solid sphere rolling without slipping) obeys
  ``x'' = (5/7) g sin(tilt) - c x'`` along the gutter (x from the centre C_g = 0, positive
  toward the robot's end, a positive tilt lowering that end), integrated by semi-implicit Euler
  in sub-steps of one step k; stops at both ends hold the ball in (inelastic by default).
* Constraints {G} (:class:`AngleConstraint`): angles must be in [-30°, 30°]; outside, the
  action is penalised in proportion to how far outside it is (the robot's command and the
  angle the human is made to hold).
* Metrics {M} (:data:`TIME_ONLY`, :data:`TIME_AND_POSTURE`): time to completion and human
  posture, named as in the catalogue of Table S1 (``time_to_completion`` and ``posture`` in
  :mod:`hrcopt.metrics`, which defines and measures them; this module holds only the
  gutter's reward rules for them). Time to completion is served by the paper's reward
  ``R = -||C_b - C_g|| * lambda`` (:class:`BallCentring`): summed over the steps until the
  ball is centred and still, it is smaller the sooner the ball is there. Human posture
  (:class:`HumanComfort`, ISO 11226 after Delleman and Dul 2007) costs
  ``-lambda_p * (degrees of the human's angle outside [-20°, 20°])``: the same "distance to
  the desired set times a gain" form as the paper's reward. Weights eps = 1 for both (Sec. 3).
  A metric set is a :class:`~hrcopt.core.MetricSet` of :class:`~hrcopt.core.WeightedReward`;
  the task, the physics, the method and the strategy never change with it.
* Method M (Eq. 8): the Bellman equation on a discretized state s = (C_b, ball velocity)
  (C_g is fixed; the robot's end-effector angle is its action, reached within one step, so it
  need not be in s for the process to be Markov). Two learners: value iteration on a
  transition model computed from the physics (:func:`gutter_mdp`: each grid state is advanced
  by the physics for each robot angle and each quadrature node of the human's noise, the
  result spread onto the neighbouring grid states by bilinear weights), and tabular Q-learning
  by trial and error on the continuous simulation (:func:`train_q_learning`).
* Strategy S: dominance, the max of Eq. 8; :meth:`GutterPolicy.decide` hands the robot's
  action values to a strategy (:class:`~hrcopt.strategies.Dominance` by default).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hrcopt.core import Action, ActionProfile, Agent, Iteration, MetricSet, WeightedReward
from hrcopt.errors import InvalidGameError, UnknownNameError
from hrcopt.methods.bellman import QLearningResult, TabularMDP, policy_evaluation, q_learning, q_values, value_iteration
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies import Dominance

GUTTER_CENTRE = 0.0
ANGLE_LIMIT = 30.0  # degrees, the constraint {G} of Sec. 3
COMFORT_LIMIT = 20.0  # degrees, the human-posture comfort range of Sec. 3


def _number(value: object, what: str, low: float | None = None, high: float | None = None,
            low_open: bool = False) -> float:
    """``value`` as a finite float in the given range, or InvalidGameError naming it."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidGameError(f"{what} must be a number, got {value!r}") from None
    bad = not math.isfinite(x) or (low is not None and (x <= low if low_open else x < low)) or (high is not None and x > high)
    if bad:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        bracket = "(" if low_open else "["
        raise InvalidGameError(f"{what} must be in {bracket}{lo}, {hi}], got {value!r}")
    return x


def _count(value: object, what: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidGameError(f"{what} must be an integer >= {minimum}, got {value!r}")
    return int(value)


# --------------------------------------------------------------------------- physics


@dataclass(frozen=True)
class GutterPhysics:
    """The ball on the gutter, in one dimension. ``length`` in m (the ball's centre moves in
    [-length/2, length/2], C_g = 0), ``friction`` c in 1/s (viscous rolling resistance),
    ``step`` the duration of one iteration k in s, integrated in ``substeps`` semi-implicit
    Euler steps; ``restitution`` e in [0, 1] of the stops (0: the ball stops dead)."""

    length: float = 1.0
    gravity: float = 9.81
    friction: float = 0.5
    step: float = 0.1
    substeps: int = 10
    restitution: float = 0.0

    ROLLING = 5.0 / 7.0  # a solid sphere rolling without slipping: a = (5/7) g sin(theta)

    def __post_init__(self) -> None:
        _number(self.length, "gutter length (m)", 0.0, None, low_open=True)
        _number(self.gravity, "gravity (m/s^2)", 0.0)
        _number(self.friction, "friction (1/s)", 0.0)
        _number(self.step, "step duration (s)", 0.0, None, low_open=True)
        _count(self.substeps, "substeps")
        _number(self.restitution, "restitution of the stops", 0.0, 1.0)

    @property
    def half_length(self) -> float:
        return self.length / 2.0

    def acceleration(self, velocity: np.ndarray | float, tilt: np.ndarray | float) -> np.ndarray:
        """x'' = (5/7) g sin(tilt) - c x' (tilt in degrees, positive: the robot's end is lower)."""
        return self.ROLLING * self.gravity * np.sin(np.radians(tilt)) - self.friction * np.asarray(velocity)

    def advance(self, position, velocity, tilt) -> tuple[np.ndarray, np.ndarray]:
        """The ball's (position, velocity) one step later with the gutter held at ``tilt``
        degrees (arrays broadcast). Semi-implicit Euler: v += a dt, then x += v dt; a ball that
        reaches a stop stays at it, its velocity reversed and scaled by the restitution."""
        if np.ndim(position) == 0 and np.ndim(velocity) == 0 and np.ndim(tilt) == 0:
            return self._advance_one(float(position), float(velocity), float(tilt))
        x = np.array(position, dtype=float, copy=True)
        v = np.array(velocity, dtype=float, copy=True)
        x, v, tilt = np.broadcast_arrays(x, v, np.asarray(tilt, dtype=float))
        x, v = x.copy(), v.copy()
        dt = self.step / self.substeps
        h = self.half_length
        for _ in range(self.substeps):
            v = v + self.acceleration(v, tilt) * dt
            x = x + v * dt
            hit = np.abs(x) >= h
            if np.any(hit):
                x = np.where(hit, np.sign(x) * h, x)
                v = np.where(hit, -self.restitution * v, v)
        return x, v

    def _advance_one(self, x: float, v: float, tilt: float) -> tuple[float, float]:
        """:meth:`advance` for one ball, in plain floats (the same arithmetic, for speed)."""
        dt = self.step / self.substeps
        h = self.half_length
        drive = self.ROLLING * self.gravity * math.sin(math.radians(tilt))
        for _ in range(self.substeps):
            v = v + (drive - self.friction * v) * dt
            x = x + v * dt
            if abs(x) >= h:
                x = math.copysign(h, x)
                v = -self.restitution * v
        return x, v


@dataclass(frozen=True)
class Grip:
    """Both agents grip the rigid gutter; each pulls it toward its own angle with a stiffness,
    the human's share being ``human_share`` = k_h / (k_h + k_r). The gutter settles at the
    stiffness-weighted mean of the two angles, and the human's hand, following the gutter,
    holds that tilt (the human's posture)."""

    human_share: float = 0.25

    def __post_init__(self) -> None:
        _number(self.human_share, "human share of the grip stiffness", 0.0, 1.0)

    def tilt(self, human_angle, robot_angle) -> np.ndarray:
        return self.human_share * np.asarray(human_angle, dtype=float) + (1.0 - self.human_share) * np.asarray(robot_angle, dtype=float)


# --------------------------------------------------------------------------- the human


@dataclass(frozen=True)
class GutterHuman:
    """A behaviour model of the human (continuous actions): each step the human aims at
    ``-centring_gain * C_b`` degrees (tilting the ball back toward the centre, gain in degrees
    per metre of offset) plus Gaussian tremor of ``noise`` degrees (i.i.d. across steps),
    clipped to their ``reach`` in degrees. ``centring_gain = 0`` is a human who just holds the
    gutter level."""

    centring_gain: float = 30.0
    noise: float = 4.0
    reach: float = 45.0

    QUADRATURE = 5  # Gauss-Hermite nodes used to integrate the tremor in the transition model

    def __post_init__(self) -> None:
        _number(self.centring_gain, "human centring gain (degrees per m)")
        _number(self.noise, "human tremor (degrees)", 0.0)
        _number(self.reach, "human reach (degrees)", 0.0, None, low_open=True)

    def mean_angle(self, position) -> np.ndarray:
        return np.clip(-self.centring_gain * np.asarray(position, dtype=float), -self.reach, self.reach)

    def act(self, position: float, velocity: float, rng: np.random.Generator) -> float:
        """The human's angle this step (one draw from ``rng``)."""
        aim = min(max(-self.centring_gain * float(position), -self.reach), self.reach)
        return min(max(aim + self.noise * float(rng.standard_normal()), -self.reach), self.reach)

    def quadrature(self) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (degrees) and weights integrating the tremor: E f(mean + noise Z) ~= sum w f(mean + o)."""
        if self.noise == 0:
            return np.zeros(1), np.ones(1)
        nodes, weights = np.polynomial.hermite_e.hermegauss(self.QUADRATURE)
        return self.noise * nodes, weights / weights.sum()


# --------------------------------------------------------------------------- {G}, {R}, {M}


@dataclass(frozen=True)
class StepOutcome:
    """What one step did, for the reward rules (arrays broadcast together): the ball's new
    position C_b (m), the gutter centre C_g, the human's angle (their action), the robot's
    commanded angle (its action), the tilt and so the angle the human holds (degrees)."""

    ball_position: np.ndarray
    ball_velocity: np.ndarray
    human_angle: np.ndarray
    robot_angle: np.ndarray
    tilt: np.ndarray
    gutter_centre: float = GUTTER_CENTRE

    @property
    def human_posture(self) -> np.ndarray:
        """The angle the human's hand holds: the tilt of the rigid gutter."""
        return self.tilt


def outside(angle, low: float, high: float) -> np.ndarray:
    """How many degrees ``angle`` lies outside [low, high] (0 inside)."""
    a = np.asarray(angle, dtype=float)
    return np.maximum(0.0, low - a) + np.maximum(0.0, a - high)


@dataclass(frozen=True)
class AngleConstraint:
    """{G} of Sec. 3: inclinations must be in [-limit, limit] degrees (30°); other values are
    penalised by ``-penalty`` per degree outside, for the robot's commanded angle and for the
    angle the human is made to hold. As a core :class:`~hrcopt.core.Constraint`,
    ``task_progress`` is 1 for an angle inside the range, -1 outside."""

    limit: float = ANGLE_LIMIT
    penalty: float = 1.0

    def __post_init__(self) -> None:
        _number(self.limit, "angle limit (degrees)", 0.0, 90.0, low_open=True)
        _number(self.penalty, "constraint penalty (per degree)", 0.0)

    def violation(self, angle) -> np.ndarray:
        return outside(angle, -self.limit, self.limit)

    def reward(self, outcome: StepOutcome) -> np.ndarray:
        return -self.penalty * (self.violation(outcome.robot_angle) + self.violation(outcome.human_posture))

    def task_progress(self, profile: ActionProfile, agent: int) -> float:
        return 1.0 if self.violation(parse_angle(profile.actions[agent])) == 0 else -1.0


def _outcome_of(iteration: Iteration, profile: ActionProfile) -> StepOutcome:
    """The outcome of a core iteration built by :meth:`GutterTask.iteration`."""
    q = iteration.quantities
    human, robot = (parse_angle(a) for a in profile.actions)
    tilt = Grip(iteration.quantity("human_share")).tilt(human, robot)
    physics = GutterPhysics(length=iteration.quantity("length"), gravity=iteration.quantity("gravity"),
                            friction=iteration.quantity("friction"), step=iteration.iteration_time,
                            substeps=int(iteration.quantity("substeps")), restitution=iteration.quantity("restitution"))
    x, v = physics.advance(iteration.quantity("ball_position"), iteration.quantity("ball_velocity"), tilt)
    return StepOutcome(x, v, np.asarray(human), np.asarray(robot), np.asarray(tilt), q.get("gutter_centre", GUTTER_CENTRE))


@dataclass(frozen=True)
class BallCentring:
    """The paper's reward (Sec. 3): ``R = -||C_b - C_g|| * lambda`` with C_b the ball's position
    after the step and ``gain`` lambda per metre. Accumulated until the ball is centred and
    still, it measures time to completion (the longer the ball is away, the lower the sum)."""

    gain: float = 2.0

    def __post_init__(self) -> None:
        _number(self.gain, "lambda of the ball-centring reward (per m)", 0.0)

    def step_reward(self, outcome: StepOutcome) -> np.ndarray:
        return -self.gain * np.abs(outcome.ball_position - outcome.gutter_centre)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return float(self.step_reward(_outcome_of(iteration, profile)))


@dataclass(frozen=True)
class HumanComfort:
    """Human posture (Sec. 3, ISO 11226 after Delleman and Dul 2007): holding the gutter at an
    angle outside [-comfort, comfort] degrees (20°) gets painful; the reward is ``-gain`` per
    degree outside, the distance to the comfortable set times a gain, like the paper's reward."""

    gain: float = 0.2
    comfort: float = COMFORT_LIMIT

    def __post_init__(self) -> None:
        _number(self.gain, "lambda of the posture reward (per degree)", 0.0)
        _number(self.comfort, "comfort limit (degrees)", 0.0, 90.0)

    def step_reward(self, outcome: StepOutcome) -> np.ndarray:
        return -self.gain * outside(outcome.human_posture, -self.comfort, self.comfort)

    def reward(self, profile: ActionProfile, agent: int, progress: tuple[float, ...], iteration: Iteration) -> float:
        return float(self.step_reward(_outcome_of(iteration, profile)))


TIME_ONLY = MetricSet(
    "time",
    (WeightedReward(("time_to_completion",), BallCentring(), 1.0),),
    "time to completion only: R = -||C_b - C_g|| * lambda",
)
TIME_AND_POSTURE = MetricSet(
    "time+posture",
    (WeightedReward(("time_to_completion",), BallCentring(), 1.0), WeightedReward(("posture",), HumanComfort(), 1.0)),
    "time to completion and human posture (comfort in [-20°, 20°]), eps = 1 each",
)
METRIC_SETS: dict[str, MetricSet] = {m.name: m for m in (TIME_ONLY, TIME_AND_POSTURE)}


def get_metric_set(name: str | MetricSet) -> MetricSet:
    """A gutter metric set by name (``time``, ``time+posture``), or the given MetricSet."""
    if isinstance(name, MetricSet):
        return name
    try:
        return METRIC_SETS[name]
    except KeyError:
        raise UnknownNameError(f"unknown gutter metric set {name!r}; expected one of {', '.join(METRIC_SETS)}") from None


def step_reward(metrics: MetricSet, constraint: AngleConstraint, outcome: StepOutcome) -> np.ndarray:
    """R(s, A_2) of Eq. 8 for the robot: the constraint penalty {G} plus the weighted metric
    rewards sum_m eps_m R_m (Eq. 7). Every term's rule must offer ``step_reward(outcome)``."""
    if not metrics.terms:
        raise InvalidGameError(f"metric set {metrics.name!r} has no metric; the gutter task needs at least one (e.g. time)")
    total = np.asarray(constraint.reward(outcome), dtype=float)
    for term in metrics.terms:
        rule = term.rule
        if not hasattr(rule, "step_reward"):
            raise InvalidGameError(
                f"metric {term.metrics} of {metrics.name!r}: its rule {type(rule).__name__} has no step_reward(outcome); "
                "gutter rules are BallCentring, HumanComfort or any object with that method"
            )
        total = total + term.weight * np.asarray(rule.step_reward(outcome), dtype=float)
    return total


def angle_name(angle: float) -> str:
    """The action name of an angle, e.g. ``+20deg``."""
    return f"{angle:+g}deg"


def parse_angle(name: str) -> float:
    text = str(name).strip().removesuffix("deg").removesuffix("°")
    try:
        return float(text)
    except ValueError:
        raise InvalidGameError(f"an angle action is a number of degrees such as '+20deg', got {name!r}") from None


# --------------------------------------------------------------------------- the task


@dataclass(frozen=True)
class GutterGrid:
    """The discretized state s = (C_b, ball velocity): ``positions`` points over the gutter,
    ``velocities`` points over [-max_speed, max_speed] m/s. A continuous state is spread onto
    its four neighbouring grid states by bilinear weights (:meth:`weights`), or mapped to the
    nearest one (:meth:`nearest`)."""

    half_length: float = 0.5
    positions: int = 31
    velocities: int = 21
    max_speed: float = 1.5

    def __post_init__(self) -> None:
        _count(self.positions, "number of grid positions", 3)
        _count(self.velocities, "number of grid velocities", 3)
        _number(self.max_speed, "grid max speed (m/s)", 0.0, None, low_open=True)

    @cached_property
    def x(self) -> np.ndarray:
        return np.linspace(-self.half_length, self.half_length, self.positions)

    @cached_property
    def v(self) -> np.ndarray:
        return np.linspace(-self.max_speed, self.max_speed, self.velocities)

    @property
    def size(self) -> int:
        return self.positions * self.velocities

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) of every grid state, state index = i_x * velocities + i_v."""
        xx, vv = np.meshgrid(self.x, self.v, indexing="ij")
        return xx.ravel(), vv.ravel()

    def _axis(self, value, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = (np.clip(value, grid[0], grid[-1]) - grid[0]) / (grid[1] - grid[0])
        lo = np.minimum(np.floor(u).astype(int), grid.size - 2)
        return lo, u - lo

    def weights(self, position, velocity) -> tuple[np.ndarray, np.ndarray]:
        """Indices [..., 4] of the neighbouring grid states and their bilinear weights [..., 4]."""
        ix, fx = self._axis(np.asarray(position, dtype=float), self.x)
        iv, fv = self._axis(np.asarray(velocity, dtype=float), self.v)
        n = self.velocities
        idx = np.stack([ix * n + iv, ix * n + iv + 1, (ix + 1) * n + iv, (ix + 1) * n + iv + 1], axis=-1)
        w = np.stack([(1 - fx) * (1 - fv), (1 - fx) * fv, fx * (1 - fv), fx * fv], axis=-1)
        return idx, w

    def nearest(self, position, velocity) -> np.ndarray | int:
        if np.ndim(position) == 0 and np.ndim(velocity) == 0:
            return self._nearest_one(float(position), float(velocity))
        ix, fx = self._axis(np.asarray(position, dtype=float), self.x)
        iv, fv = self._axis(np.asarray(velocity, dtype=float), self.v)
        return (ix + (fx >= 0.5)) * self.velocities + iv + (fv >= 0.5)

    def _nearest_one(self, position: float, velocity: float) -> int:
        h, m = self.half_length, self.max_speed
        ux = (min(max(position, -h), h) + h) / (2 * h) * (self.positions - 1)
        uv = (min(max(velocity, -m), m) + m) / (2 * m) * (self.velocities - 1)
        return int(math.floor(ux + 0.5)) * self.velocities + int(math.floor(uv + 0.5))


@dataclass(frozen=True)
class GutterTask:
    """The gutter-and-ball task: physics, grip, human behaviour, the constraint {G}, the robot's
    discretized angles, and when the task is complete: the ball within ``centre_tolerance``
    m of C_g and slower than ``still_speed`` m/s."""

    physics: GutterPhysics = field(default_factory=GutterPhysics)
    grip: Grip = field(default_factory=Grip)
    human: GutterHuman = field(default_factory=GutterHuman)
    constraint: AngleConstraint = field(default_factory=AngleConstraint)
    robot_angles: tuple[float, ...] = tuple(float(a) for a in range(-40, 41, 10))
    centre_tolerance: float = 0.05
    still_speed: float = 0.1

    def __post_init__(self) -> None:
        angles = tuple(_number(a, "robot angle (degrees)", -90.0, 90.0) for a in self.robot_angles)
        if not angles:
            raise InvalidGameError("the robot needs at least one angle; got an empty robot_angles")
        if len(set(angles)) != len(angles):
            raise InvalidGameError(f"robot angles must be distinct, got {angles}")
        object.__setattr__(self, "robot_angles", angles)
        _number(self.centre_tolerance, "centre tolerance (m)", 0.0, None, low_open=True)
        _number(self.still_speed, "still speed (m/s)", 0.0, None, low_open=True)

    # The formalization's objects, for the core API.
    def agents(self, human_angle: float) -> tuple[Agent, Agent]:
        """Agent 1 (the human, with the angle it takes this step) and agent 2 (the robot, with
        its discretized angles); durations are the step."""
        t = self.physics.step
        human = Agent("human", "human", (Action(angle_name(human_angle), t, "angle of inclination of the gutter"),))
        robot = Agent("robot", "robot", tuple(Action(angle_name(a), t, "end-effector angle") for a in self.robot_angles))
        return human, robot

    def iteration(self, position: float, velocity: float, human_angle: float) -> Iteration:
        """Iteration k as a core :class:`~hrcopt.core.Iteration` (simultaneous moves): its
        quantities let the rules' ``reward(profile, agent, progress, iteration)`` replay the step."""
        return Iteration(
            self.agents(human_angle), self.constraint, self.physics.step, order="simultaneous",
            quantities={"ball_position": float(position), "ball_velocity": float(velocity),
                        "gutter_centre": GUTTER_CENTRE, "human_share": self.grip.human_share,
                        "length": self.physics.length, "gravity": self.physics.gravity,
                        "friction": self.physics.friction, "substeps": float(self.physics.substeps),
                        "restitution": self.physics.restitution},
        )

    def complete(self, position, velocity) -> np.ndarray:
        return (np.abs(np.asarray(position) - GUTTER_CENTRE) <= self.centre_tolerance) & (np.abs(velocity) <= self.still_speed)

    def step(self, position, velocity, human_angle, robot_angle) -> StepOutcome:
        """One simultaneous step: both angles set the tilt (:class:`Grip`), the ball moves."""
        tilt = self.grip.tilt(human_angle, robot_angle)
        x, v = self.physics.advance(position, velocity, tilt)
        return StepOutcome(x, v, np.asarray(human_angle, dtype=float), np.asarray(robot_angle, dtype=float), tilt)

    def grid(self, positions: int = 31, velocities: int = 21, max_speed: float = 1.5) -> GutterGrid:
        return GutterGrid(self.physics.half_length, positions, velocities, max_speed)


# --------------------------------------------------------------------------- method M: Eq. 8


def gutter_mdp(task: GutterTask, metrics: MetricSet, grid: GutterGrid | None = None, gamma: float = 0.95) -> TabularMDP:
    """The discretized MDP of the task under a metric set: for every grid state s and robot
    angle a, the physics advances s with the human's angle at each quadrature node of its
    tremor; the next continuous state is spread over its grid neighbours by bilinear weights,
    giving P[a, s, s'], and R[a, s] is the expected :func:`step_reward`. Grid states where the
    task is complete are terminal."""
    grid = grid or task.grid()
    gamma = _number(gamma, "discount factor gamma", 0.0, 1.0, low_open=True)
    xs, vs = grid.states()
    n_s, n_a = grid.size, len(task.robot_angles)
    offsets, qw = task.human.quadrature()
    transitions = np.zeros((n_a, n_s, n_s))
    rewards = np.zeros((n_a, n_s))
    human_mean = task.human.mean_angle(xs)
    rows = np.arange(n_s)
    for a, angle in enumerate(task.robot_angles):
        for off, w in zip(offsets, qw):
            human = np.clip(human_mean + off, -task.human.reach, task.human.reach)
            outcome = task.step(xs, vs, human, angle)
            idx, bw = grid.weights(outcome.ball_position, outcome.ball_velocity)
            np.add.at(transitions[a], (np.repeat(rows, 4), idx.ravel()), (w * bw).ravel())
            rewards[a] += w * step_reward(metrics, task.constraint, outcome)
    terminal = task.complete(xs, vs)
    transitions[:, terminal, :] = 0.0
    for s in terminal.nonzero()[0]:
        transitions[:, s, s] = 1.0  # absorbing
    rewards[:, terminal] = 0.0
    return TabularMDP(transitions, rewards, terminal, gamma)


@dataclass(frozen=True)
class GutterPolicy:
    """A learned robot: action values ``q[a, s]`` on the grid (the argument of the max in
    Eq. 8). At a continuous state the values are interpolated bilinearly (``interpolate``) or
    read at the nearest grid state; a strategy S picks the angle from them (dominance)."""

    task: GutterTask
    grid: GutterGrid
    q: np.ndarray
    method: str
    metrics: MetricSet
    interpolate: bool = True

    def action_values(self, position: float, velocity: float) -> np.ndarray:
        if self.interpolate:
            idx, w = self.grid.weights(position, velocity)
            return self.q[:, idx] @ w
        return self.q[:, int(self.grid.nearest(position, velocity))]

    def greedy_index(self, position: float, velocity: float) -> int:
        """The max of Eq. 8 (ties: lowest index), the fast path of :meth:`decide`."""
        return int(np.argmax(self.action_values(position, velocity)))

    def decide(self, position: float, velocity: float, strategy=None) -> float:
        """The robot's angle (degrees) by d_{M,S} (Eq. 6): the Bellman values of the robot's
        angles form a one-agent game, which the strategy (dominance by default) solves."""
        values = self.action_values(position, velocity)
        finite = np.where(np.isfinite(values), values, np.finfo(float).min / 4)
        game = NormalFormGame(("robot",), (tuple(angle_name(a) for a in self.task.robot_angles),), finite[:, None])
        solution = (strategy or Dominance()).solve(game)
        return parse_angle(solution.profile["robot"])


@dataclass(frozen=True)
class LearningCurve:
    """The learning curve. Q-learning (``unit = "episode"``): the return and the number of
    steps of every training episode. Value iteration (``unit = "sweep"``): ``steps`` are the
    checkpoint sweeps k, ``returns`` the expected return of the policy greedy in V_k, and
    ``residual`` max |V_{k+1} - V_k| of every sweep."""

    unit: str
    returns: np.ndarray
    steps: np.ndarray
    residual: np.ndarray | None = None


@dataclass(frozen=True)
class Training:
    policy: GutterPolicy
    curve: LearningCurve
    mdp: TabularMDP | None = None
    values: np.ndarray | None = None


def start_states(task: GutterTask, count: int, rng: np.random.Generator, low: float = 0.3, high: float = 0.9) -> np.ndarray:
    """``count`` off-centre starting positions of a ball at rest: |C_b - C_g| uniform in
    [low, high] times the half-length, on either side."""
    h = task.physics.half_length
    return rng.choice([-1.0, 1.0], size=count) * rng.uniform(low * h, high * h, size=count)


def train_value_iteration(task: GutterTask, metrics: MetricSet, *, grid: GutterGrid | None = None, gamma: float = 0.95,
                          starts: np.ndarray | None = None, curve_sweeps: int = 60) -> Training:
    """Value iteration (Eq. 8) on :func:`gutter_mdp`, to convergence. The learning curve
    replays the first ``curve_sweeps`` sweeps from V = 0: the residual max |V_{k+1} - V_k| of
    every sweep (none with ``curve_sweeps=0``), and at checkpoint sweeps the exact expected return on the MDP (policy
    evaluation) of the policy greedy with respect to V_k, averaged over the start states (ball
    at rest; by default +-0.2, 0.3, 0.4 of the length)."""
    grid = grid or task.grid()
    mdp = gutter_mdp(task, metrics, grid, gamma)
    values, _ = value_iteration(mdp)
    starts = np.asarray([-0.4, -0.3, -0.2, 0.2, 0.3, 0.4]) * task.physics.length if starts is None else np.asarray(starts)
    idx, w = grid.weights(starts, np.zeros_like(starts))
    sweeps = _count(curve_sweeps, "curve sweeps", minimum=0)
    checkpoints = sorted({int(round(k)) for k in np.geomspace(1, sweeps, 14)}) if sweeps else []
    v = np.zeros(grid.size)
    returns, evaluated, residual = [], [], []
    for k in range(1, sweeps + 1):
        q = q_values(mdp, v)
        if k in checkpoints:
            try:
                pv = policy_evaluation(mdp, np.argmax(q, axis=0))
                returns.append(float(np.mean(np.sum(pv[idx] * w, axis=-1))))
            except InvalidGameError:
                returns.append(float("nan"))  # this early greedy policy never finishes
            evaluated.append(k)
        new = q.max(axis=0)
        new[mdp.terminal] = 0.0
        residual.append(float(np.max(np.abs(new - v))))
        v = new
    curve = LearningCurve("sweep", np.asarray(returns), np.asarray(evaluated), np.asarray(residual))
    q = q_values(mdp, values)
    return Training(GutterPolicy(task, grid, q, "value-iteration", metrics), curve, mdp, values)


def simulate_episode(task: GutterTask, metrics: MetricSet, choose, position: float, rng: np.random.Generator,
                     max_steps: int = 100, velocity: float = 0.0) -> dict[str, np.ndarray | float | int | None]:
    """Run one episode from (position, velocity) with ``choose(x, v) -> robot angle``; the
    human acts by its behaviour model with ``rng``. Returns the trajectory (time, ball position
    and velocity, human angle held, robot angle, reward per step), the return, and
    ``steps_to_centre`` (None if the ball was not centred and still within ``max_steps``)."""
    x, v = float(position), float(velocity)
    rows = {"time": [0.0], "ball_position": [x], "ball_velocity": [v], "human_posture": [], "robot_angle": [], "reward": []}
    done_at = 0 if bool(task.complete(x, v)) else None
    for k in range(max_steps if done_at is None else 0):
        robot = choose(x, v)
        human = task.human.act(x, v, rng)
        out = task.step(x, v, human, robot)
        r = float(step_reward(metrics, task.constraint, out))
        x, v = float(out.ball_position), float(out.ball_velocity)
        rows["time"].append((k + 1) * task.physics.step)
        rows["ball_position"].append(x)
        rows["ball_velocity"].append(v)
        rows["human_posture"].append(float(out.human_posture))
        rows["robot_angle"].append(float(robot))
        rows["reward"].append(r)
        if bool(task.complete(x, v)):
            done_at = k + 1
            break
    out = {k: np.asarray(val) for k, val in rows.items()}
    out["return"] = float(np.sum(out["reward"]))
    out["steps_to_centre"] = done_at
    return out


class _PhysicsEnvironment:
    """The continuous simulation seen through the grid (nearest state): Q-learning's world."""

    def __init__(self, task: GutterTask, metrics: MetricSet, grid: GutterGrid, starts: np.ndarray | None) -> None:
        self.task, self.metrics, self.grid, self.starts = task, metrics, grid, starts
        self.x = self.v = 0.0
        self.physics = task.physics
        self.penalty = task.constraint

    def reset(self, rng: np.random.Generator) -> int:
        if self.starts is None:
            self.x = float(start_states(self.task, 1, rng)[0])
        else:
            self.x = float(self.starts[rng.integers(len(self.starts))])
        self.v = 0.0
        return int(self.grid.nearest(self.x, self.v))

    def step(self, action: int, rng: np.random.Generator) -> tuple[int, float, bool]:
        robot = self.task.robot_angles[action]
        human = self.task.human.act(self.x, self.v, rng)
        out = self.task.step(self.x, self.v, human, robot)
        self.x, self.v = float(out.ball_position), float(out.ball_velocity)
        r = float(step_reward(self.metrics, self.penalty, out))
        return int(self.grid.nearest(self.x, self.v)), r, bool(self.task.complete(self.x, self.v))


def train_q_learning(task: GutterTask, metrics: MetricSet, *, episodes: int, rng: np.random.Generator,
                     grid: GutterGrid | None = None, gamma: float = 0.95, max_steps: int = 100,
                     starts: np.ndarray | None = None, epsilon: float | tuple[float, float] = (0.2, 0.0),
                     learning_rate: float = 1.0, learning_rate_decay: float = 0.8) -> Training:
    """Tabular Q-learning (:func:`~hrcopt.methods.bellman.q_learning`) by trial and error on
    the continuous simulation, the state observed as its nearest grid state. Episodes start
    with the ball at rest at ``starts`` (drawn from :func:`start_states` by default) and end
    when it is centred and still, or after ``max_steps``. Exploration epsilon goes from 0.2 to
    0 over the episodes; the step size of a pair visited n times is 1 / n^0.8. The learning
    curve is the return per episode."""
    if not isinstance(rng, np.random.Generator):
        raise InvalidGameError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    grid = grid or task.grid()
    env = _PhysicsEnvironment(task, metrics, grid, starts)
    result: QLearningResult = q_learning(env.step, env.reset, grid.size, len(task.robot_angles), episodes=episodes,
                                         rng=rng, gamma=gamma, max_steps=max_steps, epsilon=epsilon,
                                         learning_rate=learning_rate, learning_rate_decay=learning_rate_decay)
    curve = LearningCurve("episode", result.returns, result.steps)
    policy = GutterPolicy(task, grid, result.q, "q-learning", metrics, interpolate=False)
    return Training(policy, curve)


METHODS = ("value-iteration", "q-learning")


def train(task: GutterTask, metrics: MetricSet | str, method: str = "value-iteration", *, episodes: int = 3000,
          rng: np.random.Generator | None = None, gamma: float = 0.95, grid: GutterGrid | None = None,
          curve_sweeps: int = 60) -> Training:
    """Train the robot by ``method`` (value-iteration or q-learning) under a metric set
    (a name of :data:`METRIC_SETS` or any :class:`~hrcopt.core.MetricSet`)."""
    metrics = get_metric_set(metrics)
    if method == "value-iteration":
        return train_value_iteration(task, metrics, grid=grid, gamma=gamma, curve_sweeps=curve_sweeps)
    if method == "q-learning":
        if rng is None:
            raise InvalidGameError("q-learning draws random numbers: pass rng=numpy.random.default_rng(seed)")
        return train_q_learning(task, metrics, episodes=_count(episodes, "episodes"), rng=rng, grid=grid, gamma=gamma)
    raise UnknownNameError(f"unknown gutter method {method!r}; expected one of {', '.join(METHODS)}")


@dataclass(frozen=True)
class Behaviour:
    """Measured behaviour of a policy over evaluation episodes (all numbers come from runs)."""

    metrics: str
    method: str
    final_distance: float  # mean |C_b - C_g| at the end of the episodes, m
    steps_to_centre: float  # mean over the episodes that finished
    completed: float  # fraction of episodes that finished
    out_of_comfort: float  # fraction of steps with the human's angle outside [-20°, 20°]
    max_human_angle: float  # degrees
    mean_return: float
    episodes: tuple[Mapping[str, object], ...] = ()

    def summary(self) -> dict[str, float | str]:
        return {"metrics": self.metrics, "method": self.method, "final_distance_m": round(self.final_distance, 4),
                "steps_to_centre": round(self.steps_to_centre, 2), "completed": round(self.completed, 4),
                "out_of_comfort": round(self.out_of_comfort, 4), "max_human_angle_deg": round(self.max_human_angle, 2),
                "mean_return": round(self.mean_return, 4)}


def evaluate(policy: GutterPolicy, starts, rng: np.random.Generator, metrics: MetricSet | str | None = None,
             max_steps: int = 100, comfort: float = COMFORT_LIMIT, strategy=None) -> Behaviour:
    """Run the policy from each start (ball at rest) and measure its behaviour. Returns are
    scored with ``metrics`` (the metric set the policy learned under, by default)."""
    metrics = get_metric_set(metrics or policy.metrics)
    if strategy is None:
        def choose(x, v):
            return policy.task.robot_angles[policy.greedy_index(x, v)]
    else:
        def choose(x, v):
            return policy.decide(x, v, strategy)
    runs = [simulate_episode(policy.task, metrics, choose, float(x0), rng, max_steps) for x0 in np.asarray(starts, dtype=float)]
    if not runs:
        raise InvalidGameError("evaluation needs at least one start state")
    postures = np.concatenate([r["human_posture"] for r in runs])
    finished = [r["steps_to_centre"] for r in runs if r["steps_to_centre"] is not None]
    return Behaviour(
        metrics=policy.metrics.name, method=policy.method,
        final_distance=float(np.mean([abs(r["ball_position"][-1] - GUTTER_CENTRE) for r in runs])),
        steps_to_centre=float(np.mean(finished)) if finished else float("nan"),
        completed=len(finished) / len(runs),
        out_of_comfort=float(np.mean(np.abs(postures) > comfort)) if postures.size else 0.0,
        max_human_angle=float(np.max(np.abs(postures))) if postures.size else 0.0,
        mean_return=float(np.mean([r["return"] for r in runs])),
        episodes=tuple(runs),
    )


__all__ = [
    "GutterPhysics", "Grip", "GutterHuman", "StepOutcome", "AngleConstraint", "BallCentring", "HumanComfort",
    "TIME_ONLY", "TIME_AND_POSTURE", "METRIC_SETS", "get_metric_set", "step_reward", "GutterGrid", "GutterTask",
    "gutter_mdp", "GutterPolicy", "LearningCurve", "Training", "train_value_iteration", "train_q_learning", "train",
    "simulate_episode", "evaluate", "Behaviour", "start_states", "angle_name", "parse_angle", "outside", "METHODS",
]

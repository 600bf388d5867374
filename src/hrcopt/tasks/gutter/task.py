"""The gutter-and-ball task of Sec. 3 as a core task (:mod:`hrcopt.core.task`): a human and a
robot each hold one end of a gutter with a ball on it; their goal is to bring the ball to the
centre. :class:`GutterTask` holds the rules, :class:`GutterState` is one position E^k, and
``hrcopt.core.play_task(task, chooser)`` plays an episode through the core's one turn loop.

How the formalization of Sec. 3 is settled:

* Agents: agent 1 the human, agent 2 the robot, acting **simultaneously** (the iteration's
  order is ``"simultaneous"``: neither sees the other's current move).
* {A_1}: the human's angles of inclination, continuous. The human's behaviour
  (:class:`GutterHuman`) aims at ``-centring_gain * C_b`` degrees plus Gaussian tremor. The
  state holds the human's tremor draws (:class:`HumanTremor`), so the iteration played in a
  state offers the human exactly one action: the angle it draws there, named by its value
  (``+3.0625deg``). The set of angles the human may draw is the same every iteration, as in
  the paper; the robot's policy never reads the draw (it observes C_b and the ball's velocity).
* {A_2}: the robot end-effector's angles, discretized to :attr:`GutterTask.robot_angles`
  (-40°, -30°, ..., 40°) for the tabular methods of Eq. 8; ±40° break the constraint.
* E^k (:class:`GutterState`): the ball's position C_b and velocity, the iteration index k and
  the human's tremor. C_g is fixed, and the end-effector reaches the commanded angle within
  one step, so (C_b, velocity) is the Markov state of Eq. 8.
* Constraints {G}, rewards {R}, metric sets: :mod:`hrcopt.tasks.gutter.rules`. The iteration
  of a state carries the physical outcome of every action profile in its quantities, which
  is what the rules read; :func:`play_step` plays one iteration and computes the robot's
  reward R(s, A_2) of Eq. 8 from it.
* The task is complete when the ball is within ``centre_tolerance`` of C_g and slower than
  ``still_speed``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import ClassVar

import numpy as np

from hrcopt.core import Action, ActionProfile, Agent, DecisionFunction, Iteration, MetricSet
from hrcopt.core.checker import check_metric_set
from hrcopt.core.records import IterationRecord
from hrcopt.core.task import Chooser, Turn, by_agent, play_iteration, state_number, state_values
from hrcopt.errors import InvalidGameError, InvalidStateError, UnknownActionError
from hrcopt.tasks.gutter._checks import count, generator, number
from hrcopt.tasks.gutter.physics import Grip, GutterPhysics, scalars
from hrcopt.tasks.gutter.rules import (
    BALL_POSITION,
    BALL_VELOCITY,
    GUTTER_CENTRE,
    GUTTER_CENTRE_QUANTITY,
    HUMAN,
    METRIC_SETS,
    ROBOT,
    AngleConstraint,
    StepOutcome,
    angle_name,
    parse_angle,
    robot_reward,
)

# --------------------------------------------------------------------------- the human


class HumanTremor:
    """The human's tremor over one episode: the standard-normal draws z_0, z_1, ... (i.i.d.
    across steps), z_k taken from ``rng`` the first time iteration k needs it and kept, so a
    state that holds the stream is a fixed value (asking again gives the same z_k). Draws are
    taken in the order of k; episodes that share a generator draw in the order they are
    played. Given ``draws`` and no generator, the stream is those numbers (a node of the
    tremor's quadrature, a recorded human). Streams compare by identity."""

    __slots__ = ("_rng", "_draws")

    def __init__(self, rng: np.random.Generator | None = None, draws: Iterable[float] = ()) -> None:
        self._rng = None if rng is None else generator(rng)
        self._draws = [number(z, "a tremor draw z_k") for z in draws]
        if self._rng is None and not self._draws:
            raise InvalidGameError("a human tremor needs a numpy Generator (rng) or at least one draw")

    def __getitem__(self, k: int) -> float:
        if k < 0:
            raise InvalidGameError(f"the tremor of iteration k is defined for k >= 0, got {k}")
        while len(self._draws) <= k:
            if self._rng is None:
                raise InvalidGameError(f"the human's tremor holds {len(self._draws)} draw(s); iteration {k} needs "
                                       f"draw z_{k} (give a generator)")
            self._draws.append(float(self._rng.standard_normal()))
        return self._draws[k]

    @property
    def drawn(self) -> tuple[float, ...]:
        """The draws taken so far."""
        return tuple(self._draws)

    def __repr__(self) -> str:
        return f"HumanTremor({len(self._draws)} draws{', more from a generator' if self._rng is not None else ''})"


@dataclass(frozen=True)
class GutterHuman:
    """A behaviour model of the human (continuous actions): each step the human aims at
    ``-centring_gain * C_b`` degrees (tilting the ball back toward the centre, gain in degrees
    per metre of offset) plus Gaussian tremor of ``noise`` degrees (i.i.d. across steps),
    clipped to their ``reach`` in degrees. ``centring_gain = 0`` is a human who just holds the
    gutter level.

    It is the task's human-behaviour model (:class:`~hrcopt.humans.HumanBehaviour`): in a
    state, the one angle the human draws has probability 1."""

    centring_gain: float = 30.0
    noise: float = 4.0
    reach: float = 45.0

    QUADRATURE = 5  # Gauss-Hermite nodes used to integrate the tremor in the transition model

    def __post_init__(self) -> None:
        number(self.centring_gain, "human centring gain (degrees per m)")
        number(self.noise, "human tremor (degrees)", 0.0)
        number(self.reach, "human reach (degrees)", 0.0, None, low_open=True)

    def mean_angle(self, position) -> np.ndarray:
        """The angle the human aims at (degrees), for positions C_b (arrays elementwise)."""
        return np.clip(-self.centring_gain * np.asarray(position, dtype=float), -self.reach, self.reach)

    def angle(self, position: float, tremor: float) -> float:
        """The angle the human sets at C_b = ``position`` with tremor draw z = ``tremor``:
        ``clip(clip(-gain * C_b) + noise * z)``, clipped to the reach."""
        aim = min(max(-self.centring_gain * float(position), -self.reach), self.reach)
        return min(max(aim + self.noise * float(tremor), -self.reach), self.reach)

    def quadrature(self) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (degrees) and weights integrating the tremor: E f(mean + noise Z) ~= sum w f(mean + o)."""
        if self.noise == 0:
            return np.zeros(1), np.ones(1)
        nodes, weights = np.polynomial.hermite_e.hermegauss(self.QUADRATURE)
        return self.noise * nodes, weights / weights.sum()

    def action_probabilities(self, state: GutterState, agent: Agent) -> dict[str, float]:
        """The human's action probabilities in ``state`` (the human-behaviour protocol)."""
        if agent.kind != "human":
            raise InvalidGameError(f"the gutter's human model gives the human's actions, not those of {agent.kind} {agent.name!r}")
        return {state.human_action: 1.0}

    def choose(self, turn: Turn) -> str:
        """The human's move in the turn loop: the angle it draws in the turn's state."""
        return turn.start.human_action


# --------------------------------------------------------------------------- the grid of Eq. 8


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
        number(self.half_length, "grid half length (m)", 0.0, None, low_open=True)
        count(self.positions, "number of grid positions", 3)
        count(self.velocities, "number of grid velocities", 3)
        number(self.max_speed, "grid max speed (m/s)", 0.0, None, low_open=True)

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
        """The index of the nearest grid state (positions and speeds beyond the grid clipped)."""
        if scalars(position, velocity):
            return self._nearest_one(float(position), float(velocity))
        ix, fx = self._axis(np.asarray(position, dtype=float), self.x)
        iv, fv = self._axis(np.asarray(velocity, dtype=float), self.v)
        return (ix + (fx >= 0.5)) * self.velocities + iv + (fv >= 0.5)

    def _nearest_one(self, position: float, velocity: float) -> int:
        h, m = self.half_length, self.max_speed
        ux = (min(max(position, -h), h) + h) / (2 * h) * (self.positions - 1)
        uv = (min(max(velocity, -m), m) + m) / (2 * m) * (self.velocities - 1)
        return int(math.floor(ux + 0.5)) * self.velocities + int(math.floor(uv + 0.5))


# --------------------------------------------------------------------------- the task


@dataclass(frozen=True)
class GutterTask:
    """The gutter-and-ball task (a core :class:`~hrcopt.core.task.Task`): physics, grip, the
    human's behaviour, the constraint {G}, the robot's discretized angles, and when the task is
    complete: the ball within ``centre_tolerance`` m of C_g and slower than ``still_speed`` m/s.
    :meth:`initial_state` puts the ball at rest at ``start_position`` m, the human's tremor
    drawn from ``numpy.random.default_rng(seed)``; :meth:`state` makes any other start."""

    physics: GutterPhysics = field(default_factory=GutterPhysics)
    grip: Grip = field(default_factory=Grip)
    human: GutterHuman = field(default_factory=GutterHuman)
    constraint: AngleConstraint = field(default_factory=AngleConstraint)
    robot_angles: tuple[float, ...] = tuple(float(a) for a in range(-40, 41, 10))
    centre_tolerance: float = 0.05
    still_speed: float = 0.1
    start_position: float = -0.4
    seed: int = 0

    name: ClassVar[str] = "gutter"
    order: ClassVar[str] = "simultaneous"

    def __post_init__(self) -> None:
        angles = tuple(number(a, "robot angle (degrees)", -90.0, 90.0) for a in self.robot_angles)
        if not angles:
            raise InvalidGameError("the robot needs at least one angle; got an empty robot_angles")
        if len(set(angles)) != len(angles):
            raise InvalidGameError(f"robot angles must be distinct, got {angles}")
        object.__setattr__(self, "robot_angles", angles)
        number(self.centre_tolerance, "centre tolerance (m)", 0.0, None, low_open=True)
        number(self.still_speed, "still speed (m/s)", 0.0, None, low_open=True)
        h = self.physics.half_length
        number(self.start_position, "start position (m)", -h, h)
        if self.is_complete(float(self.start_position), 0.0):
            raise InvalidGameError(f"start position must be more than the centre tolerance {self.centre_tolerance:g} m "
                                   f"off the centre (else the task is complete from the start), got {self.start_position!r}")
        count(self.seed, "seed", minimum=0)

    # -- the task protocol

    @cached_property
    def robot(self) -> Agent:
        """Agent 2, with its discretized angles; each lasts one step."""
        return Agent(ROBOT, "robot", tuple(Action(angle_name(a), self.physics.step, "end-effector angle")
                                           for a in self.robot_angles))

    @cached_property
    def robot_actions(self) -> tuple[str, ...]:
        return self.robot.action_names

    @property
    def agents(self) -> tuple[Agent, Agent]:
        """{N}: the human (its actions are continuous: here one action "angle" stands for all
        of them; the iteration of a state names the one it draws) and the robot."""
        human = Agent(HUMAN, "human", (Action("angle", self.physics.step,
                                              f"any angle of inclination in [-{self.human.reach:g}°, {self.human.reach:g}°]"),))
        return human, self.robot

    @property
    def metric_sets(self) -> Mapping[str, MetricSet]:
        return METRIC_SETS

    @property
    def behaviour(self) -> Mapping[str, GutterHuman]:
        return {HUMAN: self.human}

    @property
    def decision(self) -> DecisionFunction:
        """d_{M,S} of Sec. 3 on the iteration of a state: the values the robot learned by
        value iteration (Eq. 8), the dominance strategy (:data:`~hrcopt.tasks.gutter.learning.GUTTER_DECISION`)."""
        from hrcopt.tasks.gutter.learning import GUTTER_DECISION  # learning builds on this module

        return GUTTER_DECISION

    def initial_state(self) -> GutterState:
        return self.state(self.start_position, 0.0, np.random.default_rng(self.seed))

    def state(self, position: float, velocity: float = 0.0,
              tremor: HumanTremor | np.random.Generator | None = None) -> GutterState:
        """The state with the ball at ``position`` m moving at ``velocity`` m/s (k = 0), the
        human's tremor drawn from a numpy Generator or given as a :class:`HumanTremor`."""
        if tremor is None:
            raise InvalidGameError("a gutter state needs the human's tremor: a numpy Generator or a HumanTremor")
        if not isinstance(tremor, HumanTremor):
            tremor = HumanTremor(generator(tremor, "tremor"))
        h = self.physics.half_length
        return GutterState(self, number(position, "ball position (m)", -h, h), number(velocity, "ball velocity (m/s)"), tremor)

    def state_document(self, state: GutterState) -> dict[str, float]:
        """A state at an iteration's start as plain JSON (:class:`~hrcopt.core.task.StateCodec`):
        the ball's position C_b (m) and velocity (m/s) and the human's tremor draw z_k of the
        iteration, ``{"ball_position": -0.4, "ball_velocity": 0.0, "tremor": 0.31}``. The
        index k and the earlier draws are not part of it: the state read back plays the same
        iteration (the same observation, the same human angle)."""
        if state.human_move is not None:
            raise InvalidStateError("a gutter state is written at an iteration's start, before the human's move")
        return {"ball_position": state.ball_position, "ball_velocity": state.ball_velocity, "tremor": state.tremor[state.step]}

    def state_from(self, document: Mapping[str, object]) -> GutterState:
        """The state a JSON object describes (see :meth:`state_document`; a key left out: the
        start position, at rest, no tremor)."""
        values = state_values(document, {"ball_position": self.start_position, "ball_velocity": 0.0, "tremor": 0.0},
                              f"task {self.name!r}")
        h = self.physics.half_length
        return GutterState(self, state_number(values["ball_position"], "ball_position", -h, h),
                           state_number(values["ball_velocity"], "ball_velocity"),
                           HumanTremor(draws=(state_number(values["tremor"], "tremor"),)))

    # -- the dynamics

    def is_complete(self, position, velocity) -> np.ndarray | bool:
        """Whether the ball is centred and still (arrays elementwise)."""
        if scalars(position, velocity):
            return abs(float(position) - GUTTER_CENTRE) <= self.centre_tolerance and abs(float(velocity)) <= self.still_speed
        return (np.abs(np.asarray(position) - GUTTER_CENTRE) <= self.centre_tolerance) & (np.abs(velocity) <= self.still_speed)

    def advance(self, position, velocity, human_angle, robot_angle) -> tuple:
        """One simultaneous step: both angles set the tilt (:class:`Grip`), the ball moves
        (:class:`GutterPhysics`). Returns (C_b, velocity, tilt) after it (arrays broadcast)."""
        tilt = self.grip.tilt(human_angle, robot_angle)
        x, v = self.physics.advance(position, velocity, tilt)
        return x, v, tilt

    def iteration_at(self, position: float, velocity: float, human_angle: float,
                     outcomes: tuple[StepOutcome, ...] | None = None, state: GutterState | None = None) -> Iteration:
        """The core iteration (simultaneous) played with the ball at (position, velocity) and
        the human drawing ``human_angle``: the human's one action, the robot's angles, and the
        quantities the rules read (:mod:`hrcopt.tasks.gutter.rules`), among them the outcome
        of every profile (computed here, or ``outcomes`` per robot angle when the caller
        computed them over a whole grid)."""
        human_action = angle_name(human_angle)
        human = Agent(HUMAN, "human", (Action(human_action, self.physics.step, "angle of inclination of the gutter"),))
        if outcomes is None:
            tilts = self.grip.tilts(human_angle, self.robot_angles)
            balls = self.physics.advance_tilts(position, velocity, tilts)
            outcomes = tuple(StepOutcome(x, v, tilt) for (x, v), tilt in zip(balls, tilts))
        quantities = {BALL_POSITION: position, BALL_VELOCITY: velocity, GUTTER_CENTRE_QUANTITY: GUTTER_CENTRE}
        for robot_action, outcome in zip(self.robot_actions, outcomes, strict=True):
            quantities.update(outcome.quantities((human_action, robot_action)))
        return Iteration((human, self.robot), self.constraint, self.physics.step, order="simultaneous",
                         quantities=quantities, state=state)

    def grid(self, positions: int = 31, velocities: int = 21, max_speed: float = 1.5) -> GutterGrid:
        return GutterGrid(self.physics.half_length, positions, velocities, max_speed)

    def check_metrics(self, metrics: MetricSet) -> MetricSet:
        """``metrics`` if it can drive the gutter's robot: it has at least one term with a
        reward rule (without one the core's combined reward is R = 1 in every step, C1 of
        Sec. 5.2, which would reward the robot for keeping the ball away from the centre), and
        the core checker finds nothing wrong with it on the initial state's iteration (a rule
        that raises, reads a quantity the gutter does not provide, or gives a non-finite R)."""
        if not isinstance(metrics, MetricSet):
            raise InvalidGameError(f"a gutter metric set must be a MetricSet, got {type(metrics).__name__}")
        if not any(term.rule is not None for term in metrics.terms):
            raise InvalidGameError(f"metric set {metrics.name!r} has no reward rule; the gutter task needs at least one "
                                   f"(e.g. 'time': BallCentring)")
        check_metric_set(self, metrics)
        return metrics


@dataclass(frozen=True)
class GutterState:
    """E^k of the gutter task (a core :class:`~hrcopt.core.task.State`): the ball's position
    C_b (m) and velocity (m/s), the iteration index ``step`` = k, the human's ``tremor``, and,
    between the two agents' moves of an iteration, the angle the human set (``human_move``).
    Immutable and hashable; make one with :meth:`GutterTask.state`."""

    task: GutterTask = field(repr=False)
    ball_position: float
    ball_velocity: float
    tremor: HumanTremor = field(repr=False)
    step: int = 0
    human_move: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.task, GutterTask) or not isinstance(self.tremor, HumanTremor):
            raise InvalidGameError("a GutterState needs a GutterTask and a HumanTremor; make one with GutterTask.state(...)")

    @property
    def complete(self) -> bool:
        return bool(self.task.is_complete(self.ball_position, self.ball_velocity))

    @property
    def observation(self) -> tuple[float, float]:
        """What the robot observes: s = (C_b, ball velocity) (not the human's draw)."""
        return self.ball_position, self.ball_velocity

    @cached_property
    def human_angle(self) -> float:
        """The angle the human draws in this iteration (degrees)."""
        return self.task.human.angle(self.ball_position, self.tremor[self.step])

    @property
    def human_action(self) -> str:
        return angle_name(self.human_angle)

    @cached_property
    def _iteration(self) -> Iteration:
        if self.complete:
            raise InvalidGameError("the task is complete (the ball is centred and still): no iteration is played")
        return self.task.iteration_at(self.ball_position, self.ball_velocity, self.human_angle, state=self)

    def iteration(self) -> Iteration:
        """The iteration played in this state (its ``state`` is this state)."""
        return self._iteration

    def legal_actions(self, agent: int) -> tuple[str, ...]:
        if agent == 0:
            return (self.human_action,)
        if agent == 1:
            return self.task.robot_actions
        raise InvalidGameError(f"the gutter task has agents 0 (human) and 1 (robot), got agent {agent!r}")

    def apply(self, agent: int, action: str) -> GutterState:
        """The human's move (agent 0) records its angle; the robot's (agent 1) then moves the
        ball one step with both angles: both act at once (Sec. 3)."""
        if agent == 0:
            if action != self.human_action:
                raise UnknownActionError(f"the human's only action in this state is {self.human_action!r} "
                                         f"(the angle it draws), got {action!r}")
            if self.human_move is not None:
                raise InvalidGameError("the human already set its angle in this iteration")
            return replace(self, human_move=self.human_angle)
        if agent == 1:
            if action not in self.task.robot_actions:
                raise UnknownActionError(f"unknown action {action!r} for robot {ROBOT!r}; expected one of "
                                         f"{', '.join(self.task.robot_actions)}")
            if self.human_move is None:
                raise InvalidGameError("both agents act at once (Sec. 3): apply the human's angle (agent 0) before the robot's")
            x, v, _ = self.task.advance(self.ball_position, self.ball_velocity, self.human_move, parse_angle(action))
            return GutterState(self.task, float(x), float(v), self.tremor, self.step + 1)
        raise InvalidGameError(f"the gutter task has agents 0 (human) and 1 (robot), got agent {agent!r}")


# --------------------------------------------------------------------------- one step of Eq. 8

EPISODE_STEPS = 100  # the default horizon of an episode: 100 steps of 0.1 s


@dataclass(frozen=True)
class GutterStep:
    """One iteration played by the core turn loop: the state s it started in, its iteration,
    the record of the moves, the state s' it led to and the robot's reward R(s, A_2) (Eq. 8).
    In the record, the human's move carries as its value the angle the human's hand held
    (the gutter's tilt), which the catalogue's posture metric reads."""

    start: GutterState
    iteration: Iteration
    record: IterationRecord
    state: GutterState
    reward: float

    @property
    def profile(self) -> ActionProfile:
        return self.iteration.profile(self.record.actions)

    @property
    def outcome(self) -> StepOutcome:
        return StepOutcome.of(self.iteration, self.profile)

    @property
    def robot_angle(self) -> float:
        return parse_angle(self.profile[ROBOT])

    @property
    def human_angle(self) -> float:
        return self.start.human_angle


def robot_plays(action: str) -> Chooser:
    """The robot's chooser that plays ``action`` (an angle name such as ``+20deg``)."""
    return lambda turn: action


def play_step(state: GutterState, robot: Chooser, metrics: MetricSet) -> GutterStep:
    """Play one iteration from ``state`` through the core turn loop (the human draws its
    angle, the robot's move is ``robot(turn)``) and reward it under ``metrics`` (R(s, A_2) of
    Eq. 8 by :func:`~hrcopt.tasks.gutter.rules.robot_reward`)."""
    after, record = play_iteration(state, by_agent({HUMAN: state.task.human.choose, ROBOT: robot}))
    iteration = state.iteration()
    profile = iteration.profile(record.actions)
    held = StepOutcome.of(iteration, profile).human_posture
    record = IterationRecord(tuple(replace(m, value=held) if m.agent == HUMAN else m for m in record.moves), record.order)
    reward = robot_reward(metrics, state.task.constraint, iteration, profile)
    return GutterStep(state, iteration, record, after, reward)

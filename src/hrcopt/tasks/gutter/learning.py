"""The robot of the gutter task learns by the Bellman equation (Eq. 8):
V(s) = max_{A_2,a} ( R(s, A_2,a) + gamma V(s') ), on the discretized state s = (C_b, ball
velocity) of :class:`~hrcopt.tasks.gutter.task.GutterGrid`.

* Value iteration (:func:`train_value_iteration`) on a transition model computed from the
  physics (:func:`gutter_mdp`): each grid state is advanced for each robot angle and each
  quadrature node of the human's tremor, the result spread onto the neighbouring grid states
  by bilinear weights; R(s, A_2) is the expected reward of the step, every term computed by
  the rules' one protocol on the iteration of that step (:func:`~hrcopt.tasks.gutter.rules.robot_reward`).
* Tabular Q-learning (:func:`train_q_learning`, by :func:`hrcopt.methods.bellman.q_learning`)
  by trial and error on the continuous simulation, seen through a Gymnasium environment
  (:class:`GutterEnv`: ``reset(seed=...) -> (obs, info)``, ``step(action) -> (obs, reward,
  terminated, truncated, info)``), the observation mapped to its nearest grid state.
* Strategy S: dominance, the max of Eq. 8; :meth:`GutterPolicy.decide` hands the robot's
  action values to a strategy (:class:`~hrcopt.strategies.Dominance` by default).
* d_{M,S} on one iteration (:data:`GUTTER_DECISION`, the task's ``decision``): the method
  :class:`LearnedValues` models the iteration played in a state by the values value
  iteration learned, which dominance solves (what ``POST /v1/decide`` answers for the task).

The metric set is the only thing that changes between learning for time and learning for
time and posture: the task, its physics, the method and the strategy stay the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from hrcopt.core import DecisionFunction, Iteration, MetricSet
from hrcopt.core.memo import BoundedCache
from hrcopt.core.task import Chooser
from hrcopt.errors import InvalidGameError, UnknownActionError, UnknownNameError
from hrcopt.methods.bellman import QLearningResult, TabularMDP, policy_evaluation, q_learning, q_values, value_iteration
from hrcopt.methods.normal_form import NormalFormGame
from hrcopt.strategies import Dominance
from hrcopt.tasks.gutter._checks import count, generator, number
from hrcopt.tasks.gutter.rules import (
    TIME_ONLY,
    StepOutcome,
    get_metric_set,
    parse_angle,
    robot_reward,
)
from hrcopt.tasks.gutter.task import EPISODE_STEPS, GutterGrid, GutterState, GutterTask, HumanTremor, play_step, robot_plays

# --------------------------------------------------------------------------- method M: Eq. 8


def gutter_mdp(task: GutterTask, metrics: MetricSet, grid: GutterGrid | None = None, gamma: float = 0.95) -> TabularMDP:
    """The discretized MDP of the task under a metric set (Eq. 8): for every grid state s and
    robot angle a, the physics advances s with the human's angle at each quadrature node of
    its tremor; the next continuous state is spread over its grid neighbours by bilinear
    weights, giving P[a, s, s'], and R[a, s] is the quadrature-weighted
    :func:`~hrcopt.tasks.gutter.rules.robot_reward` on the iteration played in s with the
    human at that node (the physics over the whole grid at once; the rules once per state,
    node and angle). Grid states where the task is complete are terminal."""
    grid = grid or task.grid()
    gamma = number(gamma, "discount factor gamma", 0.0, 1.0, low_open=True)
    task.check_metrics(metrics)
    xs, vs = grid.states()
    n_s, n_a = grid.size, len(task.robot_angles)
    offsets, qw = task.human.quadrature()
    transitions = np.zeros((n_a, n_s, n_s))
    rewards = np.zeros((n_a, n_s))
    terminal = task.is_complete(xs, vs)
    human_mean = task.human.mean_angle(xs)
    rows = np.repeat(np.arange(n_s), 4)
    for off, w in zip(offsets, qw):
        human = np.clip(human_mean + off, -task.human.reach, task.human.reach)
        after = [task.advance(xs, vs, human, angle) for angle in task.robot_angles]
        for a, (x2, v2, _) in enumerate(after):
            idx, bw = grid.weights(x2, v2)
            np.add.at(transitions[a], (rows, idx.ravel()), (w * bw).ravel())
        for s in np.flatnonzero(~terminal):
            outcomes = tuple(StepOutcome(x2[s], v2[s], tilt[s]) for x2, v2, tilt in after)
            iteration = task.iteration_at(xs[s], vs[s], human[s], outcomes)
            human_action = iteration.agents[0].action_names[0]
            for a, robot_action in enumerate(task.robot_actions):
                profile = iteration.profile((human_action, robot_action))
                rewards[a, s] += w * robot_reward(metrics, task.constraint, iteration, profile)
    if not np.all(np.isfinite(rewards)):
        a, s = np.argwhere(~np.isfinite(rewards))[0]
        raise InvalidGameError(f"metric set {metrics.name!r} gives a non-finite reward {float(rewards[a, s])!r} to robot angle "
                               f"{task.robot_actions[a]} at C_b = {xs[s]:g} m, velocity {vs[s]:g} m/s; expected finite numbers")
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

    def finite_values(self, position: float, velocity: float) -> np.ndarray:
        """:meth:`action_values` with an angle never available worth less than any other (a
        finite payoff for the strategy)."""
        values = self.action_values(position, velocity)
        return np.where(np.isfinite(values), values, np.finfo(float).min / 4)

    def decide_action(self, position: float, velocity: float, strategy=None) -> str:
        """The robot's action (an angle name) by d_{M,S} (Eq. 6): the Bellman values of the
        robot's angles form a one-agent game, which the strategy (dominance by default) solves."""
        game = NormalFormGame(("robot",), (self.task.robot_actions,), self.finite_values(position, velocity)[:, None])
        return (strategy or Dominance()).solve(game).profile["robot"]

    def decide(self, position: float, velocity: float, strategy=None) -> float:
        """The robot's angle (degrees) by :meth:`decide_action`."""
        return parse_angle(self.decide_action(position, velocity, strategy))

    def chooser(self, strategy=None) -> Chooser:
        """The robot's move in the core turn loop, from what it observes in the turn's state
        (C_b, velocity): the greedy angle, or the strategy's choice when one is given."""
        if strategy is None:
            actions = self.task.robot_actions
            return lambda turn: actions[self.greedy_index(*turn.start.observation)]
        return lambda turn: self.decide_action(*turn.start.observation, strategy)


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
    """What a learner produced: the policy, its learning curve and, for value iteration, the
    MDP and its optimal values V."""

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
    every sweep (none with ``curve_sweeps=0``), and at checkpoint sweeps the exact expected
    return on the MDP (policy evaluation) of the policy greedy with respect to V_k, averaged
    over the start states (ball at rest; by default +-0.2, 0.3, 0.4 of the length)."""
    grid = grid or task.grid()
    mdp = gutter_mdp(task, metrics, grid, gamma)
    values, _ = value_iteration(mdp)
    starts = np.asarray([-0.4, -0.3, -0.2, 0.2, 0.3, 0.4]) * task.physics.length if starts is None else np.asarray(starts)
    idx, w = grid.weights(starts, np.zeros_like(starts))
    sweeps = count(curve_sweeps, "curve sweeps", minimum=0)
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


#: The robots :func:`trained_policy` trained, per (task, metric set).
_TRAINED = BoundedCache(16)


def trained_policy(task: GutterTask, metrics: MetricSet) -> GutterPolicy:
    """The robot value iteration trains for ``task`` under ``metrics`` (Eq. 8 on the task's
    default grid, gamma 0.95), trained once per (task, metric set)."""
    key = (task, metrics)
    policy = _TRAINED.get(key)
    if policy is None:
        policy = _TRAINED.put(key, train_value_iteration(task, metrics, curve_sweeps=0).policy)
    return policy


@dataclass(frozen=True)
class LearnedValues:
    """Method M of the gutter task (Sec. 3): the robot's values Q(s, A_2,a) = R(s, A_2,a) +
    gamma V(s') of its angles in the state s the iteration is played in, V learned by value
    iteration (Eq. 8, :func:`trained_policy`). The game is the iteration's normal form (both
    agents act at once), the human's one action being the angle it draws in s, and the robot's
    values the payoffs of both (a team); dominance, the max of Eq. 8, then picks the angle
    (:data:`GUTTER_DECISION`). The utility function f_u is not used: Eq. 8's values are the
    payoffs."""

    name: ClassVar[str] = "value-iteration"
    plans_ahead: ClassVar[bool] = True

    def build(self, iteration: Iteration, metrics: MetricSet, utility: Any) -> NormalFormGame:
        state = iteration.state
        if not isinstance(state, GutterState):
            raise InvalidGameError("the gutter's learned values are those of a gutter state: give an iteration played in one "
                                   f"(GutterState.iteration()), got one played in {type(state).__name__}")
        values = trained_policy(state.task, metrics).finite_values(*state.observation)
        human, robot = iteration.agents
        return NormalFormGame((human.name, robot.name), (human.action_names, robot.action_names),
                              np.repeat(values[None, :, None], 2, axis=2))


#: d_{M,S} of the gutter task (Sec. 3): the learned values of Eq. 8, the dominance strategy.
GUTTER_DECISION = DecisionFunction(LearnedValues(), Dominance())


# --------------------------------------------------------------------------- the Gymnasium environment


class GutterEnv(gymnasium.Env):
    """The gutter task seen by the robot, as a Gymnasium environment. Each ``step(action)``
    plays one iteration of the task through the core turn loop (the human draws its angle,
    the robot commands ``robot_angles[action]``) and returns the robot's reward R(s, A_2) of
    Eq. 8 under the metric set.

    * observation: s = (C_b, ball velocity) as float64 (the robot does not see the human's draw);
    * action: ``Discrete(len(task.robot_angles))``, the index of a robot angle;
    * ``terminated`` when the ball is centred and still, ``truncated`` after ``max_steps``;
    * ``reset(seed=..., options={"position": m, "velocity": m/s})``: without a position the
      ball starts at rest at one of ``starts`` (drawn uniformly), or at
      :func:`start_states`' distribution. Every draw (start, human tremor) uses the env's
      ``np_random``: seed it (``reset(seed=...)`` or ``env.np_random = generator``) for a
      reproducible run, as the library's learners do; unseeded, Gymnasium seeds it from the
      operating system;
    * ``info``: the step k, the human's angle, the angle it holds and the robot's angle."""

    metadata = {"render_modes": []}

    def __init__(self, task: GutterTask | None = None, metrics: MetricSet | str = TIME_ONLY, *,
                 max_steps: int = EPISODE_STEPS, starts=None) -> None:
        self.task = task if task is not None else GutterTask()
        if not isinstance(self.task, GutterTask):
            raise InvalidGameError(f"GutterEnv needs a GutterTask, got {type(self.task).__name__}")
        self.metrics = self.task.check_metrics(get_metric_set(metrics))
        self.max_steps = count(max_steps, "max_steps")
        h = self.task.physics.half_length
        if starts is not None:
            starts = np.asarray([number(x, "start position (m)", -h, h) for x in np.ravel(starts)])
            if starts.size == 0:
                raise InvalidGameError("starts must hold at least one start position (m), got none")
        self.starts = starts
        self.observation_space = spaces.Box(np.array([-h, -np.inf]), np.array([h, np.inf]), dtype=np.float64)
        self.action_space = spaces.Discrete(len(self.task.robot_angles))
        self.state = None
        self.steps = 0

    def _observation(self) -> np.ndarray:
        return np.array(self.state.observation, dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"position", "velocity"})
        if unknown:
            raise InvalidGameError(f"unknown reset option {unknown[0]!r}; expected position, velocity")
        if "position" in options:
            position = options["position"]
        elif self.starts is None:
            position = float(start_states(self.task, 1, self.np_random)[0])
        else:
            position = float(self.starts[self.np_random.integers(len(self.starts))])
        self.state = self.task.state(position, options.get("velocity", 0.0), HumanTremor(self.np_random))
        self.steps = 0
        return self._observation(), {"step": 0}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.state is None:
            raise InvalidGameError("call reset() before step()")
        if self.state.complete or self.steps >= self.max_steps:
            raise InvalidGameError("the episode is over (terminated or truncated); call reset()")
        if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not self.action_space.contains(int(action)):
            raise UnknownActionError(f"the robot's action is the index of an angle in 0..{self.action_space.n - 1} "
                                     f"({', '.join(self.task.robot_actions)}), got {action!r}")
        step = play_step(self.state, robot_plays(self.task.robot_actions[int(action)]), self.metrics)
        self.state = step.state
        self.steps += 1
        terminated = self.state.complete
        truncated = not terminated and self.steps >= self.max_steps
        info = {"step": self.steps, "human_angle": step.human_angle, "human_posture": step.outcome.human_posture,
                "robot_angle": step.robot_angle}
        return self._observation(), float(step.reward), terminated, truncated, info


def train_q_learning(task: GutterTask, metrics: MetricSet, *, episodes: int, rng: np.random.Generator,
                     grid: GutterGrid | None = None, gamma: float = 0.95, max_steps: int = EPISODE_STEPS,
                     starts: np.ndarray | None = None, epsilon: float | tuple[float, float] = (0.2, 0.0),
                     learning_rate: float = 1.0, learning_rate_decay: float = 0.8) -> Training:
    """Tabular Q-learning (:func:`~hrcopt.methods.bellman.q_learning`) by trial and error on
    the continuous simulation (:class:`GutterEnv`), the observation mapped to its nearest grid
    state. Episodes start with the ball at rest at ``starts`` (drawn from :func:`start_states`
    by default) and end when it is centred and still, or after ``max_steps``. Exploration
    epsilon goes from 0.2 to 0 over the episodes; the step size of a pair visited n times is
    1 / n^0.8. ``rng`` makes every draw, the learner's and the environment's (it becomes the
    env's ``np_random``). The learning curve is the return per episode."""
    rng = generator(rng)
    grid = grid or task.grid()
    env = GutterEnv(task, metrics, max_steps=max_steps, starts=starts)
    env.np_random = rng

    def env_reset(_: np.random.Generator) -> int:
        obs, _ = env.reset()
        return int(grid.nearest(obs[0], obs[1]))

    def env_step(action: int, _: np.random.Generator) -> tuple[int, float, bool]:
        obs, reward, terminated, _, _ = env.step(action)
        return int(grid.nearest(obs[0], obs[1])), reward, terminated

    result: QLearningResult = q_learning(env_step, env_reset, grid.size, len(task.robot_angles), episodes=episodes,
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
    (a name of :data:`~hrcopt.tasks.gutter.rules.METRIC_SETS` or any :class:`~hrcopt.core.MetricSet`)."""
    metrics = get_metric_set(metrics)
    if method == "value-iteration":
        return train_value_iteration(task, metrics, grid=grid, gamma=gamma, curve_sweeps=curve_sweeps)
    if method == "q-learning":
        if rng is None:
            raise InvalidGameError("q-learning draws random numbers: pass rng=numpy.random.default_rng(seed)")
        return train_q_learning(task, metrics, episodes=count(episodes, "episodes"), rng=rng, grid=grid, gamma=gamma)
    raise UnknownNameError(f"unknown gutter method {method!r}; expected one of {', '.join(METHODS)}")

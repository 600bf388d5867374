"""Measured behaviour of a robot on the gutter task (Sec. 3): episodes played through the
core turn loop (:func:`~hrcopt.tasks.gutter.task.play_step`, which calls
:func:`hrcopt.core.task.play_iteration`), and what they show: how close and how fast the ball
gets to the centre, and how often the human is made to hold the gutter outside the comfort
range. Every number comes from runs; every draw from the Generator given."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hrcopt.core import MetricSet
from hrcopt.core.records import GameRecord
from hrcopt.core.task import Chooser
from hrcopt.errors import InvalidGameError
from hrcopt.tasks.gutter._checks import count, generator
from hrcopt.tasks.gutter.learning import GutterPolicy
from hrcopt.tasks.gutter.rules import COMFORT_LIMIT, GUTTER_CENTRE, get_metric_set
from hrcopt.tasks.gutter.task import EPISODE_STEPS, GutterStep, GutterTask, play_step


@dataclass(frozen=True)
class Episode:
    """One episode: per state s^0..s^K the ``time`` (s), ``ball_position`` C_b and
    ``ball_velocity``; per step k the ``human_angle`` it drew, the ``human_posture`` it held,
    the ``robot_angle`` and the ``reward`` R(s, A_2); the core ``record`` of the moves;
    ``steps_to_centre`` K when the ball ended centred and still, else None (cut at the
    horizon)."""

    time: np.ndarray
    ball_position: np.ndarray
    ball_velocity: np.ndarray
    human_angle: np.ndarray
    human_posture: np.ndarray
    robot_angle: np.ndarray
    reward: np.ndarray
    record: GameRecord
    steps_to_centre: int | None

    @property
    def episode_return(self) -> float:
        """The undiscounted return: the sum of the rewards."""
        return float(np.sum(self.reward))

    @classmethod
    def from_steps(cls, task: GutterTask, start_position: float, start_velocity: float, steps: list[GutterStep],
                   complete: bool) -> Episode:
        n = len(steps)
        outcomes = [s.outcome for s in steps]
        return cls(
            time=np.arange(n + 1) * task.physics.step,
            ball_position=np.array([start_position] + [s.state.ball_position for s in steps]),
            ball_velocity=np.array([start_velocity] + [s.state.ball_velocity for s in steps]),
            human_angle=np.array([s.human_angle for s in steps]),
            human_posture=np.array([o.human_posture for o in outcomes]),
            robot_angle=np.array([s.robot_angle for s in steps]),
            reward=np.array([s.reward for s in steps]),
            record=GameRecord(tuple(s.record for s in steps)),
            steps_to_centre=n if complete else None,
        )


def simulate_episode(task: GutterTask, metrics: MetricSet, robot: Chooser, position: float, rng: np.random.Generator,
                     max_steps: int = EPISODE_STEPS, velocity: float = 0.0) -> Episode:
    """Play one episode from (position, velocity): every iteration through the core turn loop,
    the robot's move ``robot(turn)`` (e.g. :meth:`GutterPolicy.chooser`), the human's tremor
    drawn from ``rng``; each step rewarded under ``metrics``. It ends when the ball is centred
    and still, or after ``max_steps`` iterations."""
    task.check_metrics(metrics)
    state = task.state(position, velocity, generator(rng))
    max_steps = count(max_steps, "max_steps", minimum=0)
    steps: list[GutterStep] = []
    while not state.complete and len(steps) < max_steps:
        steps.append(play_step(state, robot, metrics))
        state = steps[-1].state
    return Episode.from_steps(task, float(position), float(velocity), steps, state.complete)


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
    median_human_angle: float  # median |angle the human holds| over the steps, degrees
    p90_human_angle: float  # its 90th percentile, degrees
    robot_angle_steps: Mapping[str, int]  # how many steps the robot commanded each angle
    mean_return: float
    episodes: tuple[Episode, ...] = ()

    def summary(self) -> dict[str, float | str | dict[str, int]]:
        return {"metrics": self.metrics, "method": self.method, "final_distance_m": round(self.final_distance, 4),
                "steps_to_centre": round(self.steps_to_centre, 2), "completed": round(self.completed, 4),
                "out_of_comfort": round(self.out_of_comfort, 4), "max_human_angle_deg": round(self.max_human_angle, 2),
                "median_human_angle_deg": round(self.median_human_angle, 2),
                "p90_human_angle_deg": round(self.p90_human_angle, 2),
                "robot_angle_steps": dict(self.robot_angle_steps), "mean_return": round(self.mean_return, 4)}


def evaluate(policy: GutterPolicy, starts, rng: np.random.Generator, metrics: MetricSet | str | None = None,
             max_steps: int = EPISODE_STEPS, comfort: float = COMFORT_LIMIT, strategy=None) -> Behaviour:
    """Run the policy from each start (ball at rest) and measure its behaviour. Returns are
    scored with ``metrics`` (the metric set the policy learned under, by default); the robot
    takes the greedy angle, or the ``strategy``'s choice (:meth:`GutterPolicy.decide`)."""
    metrics = get_metric_set(metrics or policy.metrics)
    starts = np.asarray(starts, dtype=float).ravel()
    if starts.size == 0:
        raise InvalidGameError("evaluation needs at least one start state, got none")
    robot = policy.chooser(strategy)
    runs = tuple(simulate_episode(policy.task, metrics, robot, float(x0), rng, max_steps) for x0 in starts)
    postures = np.abs(np.concatenate([r.human_posture for r in runs]))
    commanded = np.concatenate([r.robot_angle for r in runs])
    finished = [r.steps_to_centre for r in runs if r.steps_to_centre is not None]
    return Behaviour(
        metrics=policy.metrics.name, method=policy.method,
        final_distance=float(np.mean([abs(r.ball_position[-1] - GUTTER_CENTRE) for r in runs])),
        steps_to_centre=float(np.mean(finished)) if finished else float("nan"),
        completed=len(finished) / len(runs),
        out_of_comfort=float(np.mean(postures > comfort)) if postures.size else 0.0,
        max_human_angle=float(np.max(postures)) if postures.size else 0.0,
        median_human_angle=float(np.median(postures)) if postures.size else 0.0,
        p90_human_angle=float(np.percentile(postures, 90)) if postures.size else 0.0,
        robot_angle_steps={name: int(np.sum(commanded == angle))
                           for name, angle in zip(policy.task.robot_actions, policy.task.robot_angles)},
        mean_return=float(np.mean([r.episode_return for r in runs])),
        episodes=runs,
    )

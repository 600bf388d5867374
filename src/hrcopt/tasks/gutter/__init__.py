"""The gutter-and-ball task of Sec. 3 (after Ghadirzadeh et al., 2016): a human and a robot each
hold one end of a gutter with a ball on it and bring the ball to the centre, acting at once.
The robot learns by the Bellman equation (Eq. 8) and chooses by dominance; changing the metric
set from time to time and posture is the only change that changes its behaviour.

One module per job:

* :mod:`~hrcopt.tasks.gutter.physics`: the ball on the gutter and the grip (no agents);
* :mod:`~hrcopt.tasks.gutter.rules`: the constraint {G}, the rewards {R} as core reward rules,
  the metric sets ``time`` and ``time+posture``, R(s, A_2) of Eq. 8;
* :mod:`~hrcopt.tasks.gutter.task`: the task and its states under the core task protocol,
  the human's behaviour, the grid of Eq. 8, one step through the core turn loop;
* :mod:`~hrcopt.tasks.gutter.learning`: value iteration on the discretized MDP, Q-learning
  on a Gymnasium environment, the learned policy;
* :mod:`~hrcopt.tasks.gutter.evaluation`: episodes and their measured behaviour.
"""

from hrcopt.tasks.gutter.evaluation import Behaviour, Episode, evaluate, simulate_episode
from hrcopt.tasks.gutter.learning import (
    METHODS,
    GutterEnv,
    GutterPolicy,
    LearningCurve,
    Training,
    gutter_mdp,
    start_states,
    train,
    train_q_learning,
    train_value_iteration,
)
from hrcopt.tasks.gutter.physics import Grip, GutterPhysics
from hrcopt.tasks.gutter.rules import (
    ANGLE_LIMIT,
    COMFORT_LIMIT,
    GUTTER_CENTRE,
    METRIC_SETS,
    TIME_AND_POSTURE,
    TIME_ONLY,
    AngleConstraint,
    BallCentring,
    HumanComfort,
    StepOutcome,
    angle_name,
    get_metric_set,
    outcome_key,
    outcome_quantity,
    outside,
    parse_angle,
    robot_reward,
)
from hrcopt.tasks.gutter.task import (
    EPISODE_STEPS,
    GutterGrid,
    GutterHuman,
    GutterState,
    GutterStep,
    GutterTask,
    HumanTremor,
    play_step,
    robot_plays,
)

__all__ = [
    "ANGLE_LIMIT", "COMFORT_LIMIT", "EPISODE_STEPS", "GUTTER_CENTRE", "METHODS", "METRIC_SETS", "TIME_AND_POSTURE",
    "TIME_ONLY", "AngleConstraint", "BallCentring", "Behaviour", "Episode", "Grip", "GutterEnv", "GutterGrid",
    "GutterHuman", "GutterPhysics", "GutterPolicy", "GutterState", "GutterStep", "GutterTask", "HumanComfort",
    "HumanTremor", "LearningCurve", "StepOutcome", "Training", "angle_name", "evaluate",
    "get_metric_set", "gutter_mdp", "outcome_key", "outcome_quantity", "outside", "parse_angle", "play_step",
    "robot_plays", "robot_reward", "simulate_episode", "start_states", "train", "train_q_learning",
    "train_value_iteration",
]

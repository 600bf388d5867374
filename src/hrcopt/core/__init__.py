"""The formalization of Sec. 3, task-independent: agents and actions (Eq. 2-4), action and
utility profiles (Eq. 5, 7), constraints {G}, rewards {R}, metrics {M} with weights {eps}, the
utility function f_u (Eq. 7, 12) and the decision function d_{M,S} (Eq. 6). No task, no I/O."""

from hrcopt.core.agents import Action, Agent
from hrcopt.core.decision import DecisionFunction
from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.core.utility import (
    Constraint,
    Iteration,
    MetricSet,
    RewardRule,
    UtilityFunction,
    WeightedReward,
    check_probabilities,
    time_scaled_utility,
)

__all__ = [
    "Action", "Agent", "ActionProfile", "UtilityProfile", "Constraint", "Iteration", "MetricSet",
    "RewardRule", "UtilityFunction", "WeightedReward", "DecisionFunction", "check_probabilities",
    "time_scaled_utility",
]

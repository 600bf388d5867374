"""The formalization of Sec. 3, task-independent: agents and actions (Eq. 2-4), action and
utility profiles (Eq. 5, 7), constraints {G}, rewards {R}, metrics {M} with weights {eps} and
the quantities rules read, the utility function f_u (Eq. 7, 12), the decision function
d_{M,S} (Eq. 6) with its Method / Strategy / Solution protocols, and the task protocol (a task
makes states; a state knows its iteration, applies one agent's action, says when the task is
complete; its states written and read as plain JSON) with the one turn loop, and the one registry type of
named things. No task, no I/O."""

from hrcopt.core.agents import Action, Agent
from hrcopt.core.decision import DecisionFunction, Game, Method, Solution, Strategy
from hrcopt.core.profiles import ActionProfile, UtilityProfile
from hrcopt.core.records import GameRecord, IterationRecord, Move
from hrcopt.core.registry import Registry
from hrcopt.core.task import (
    PlayedTask,
    State,
    StateCodec,
    Task,
    Turn,
    by_agent,
    play_iteration,
    play_task,
    read_state,
    replay,
    write_state,
)
from hrcopt.core.iteration import Constraint, Iteration, check_probabilities
from hrcopt.core.utility import MetricSet, Quantity, QuantityContext, RewardRule, UtilityFunction, WeightedReward, time_scaled_utility

__all__ = [
    "Action", "Agent", "ActionProfile", "UtilityProfile", "Constraint", "Iteration", "MetricSet", "Quantity",
    "QuantityContext", "RewardRule", "UtilityFunction", "WeightedReward", "DecisionFunction", "Game", "Method",
    "Solution", "Strategy", "GameRecord", "IterationRecord", "Move", "PlayedTask", "State", "StateCodec", "Task", "Turn",
    "by_agent", "play_iteration", "play_task", "read_state", "Registry", "replay", "write_state", "check_probabilities", "time_scaled_utility",
]

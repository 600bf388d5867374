"""hrcopt: human-robot collaboration decision-making with changeable performance metrics.

An implementation of Hani Daniel Zakaria, Lengagne, Corrales Ramon and Mezouar, "General
Framework for the Optimization of the Human-Robot Collaboration Decision-Making Process Through
the Ability to Change Performance Metrics", Frontiers in Robotics and AI 8 (2021).

The decision function d_{M,S} (Eq. 6) combines a method M and a strategy S, picked by name::

    from hrcopt import decision_function
    from hrcopt.tasks.assembly import AssemblyTask, Durations, C1, C2
    d = decision_function("pief", "spe")
    iteration = AssemblyTask(Durations((20, 0, 20), (60, 0, 60))).iteration()
    d.decide(iteration, C2, {"human": "g"}).profile["robot"]   # 'w'
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hrcopt.errors import HrcoptError
from hrcopt.lazy import lazy_attributes

__version__ = "0.1.0"

#: What ``hrcopt`` offers at the top, imported on first use (a command line that only prints
#: its help does not load numpy).
_LAZY = {
    "Action": "hrcopt.core", "ActionProfile": "hrcopt.core", "Agent": "hrcopt.core", "DecisionFunction": "hrcopt.core",
    "Iteration": "hrcopt.core", "MetricSet": "hrcopt.core", "UtilityFunction": "hrcopt.core",
    "UtilityProfile": "hrcopt.core", "WeightedReward": "hrcopt.core", "HumanModel": "hrcopt.tasks.assembly",
    "get_method": "hrcopt.methods", "register_method": "hrcopt.methods", "get_strategy": "hrcopt.strategies",
    "register_strategy": "hrcopt.strategies",
}

if TYPE_CHECKING:  # pragma: no cover
    from hrcopt.core import (Action, ActionProfile, Agent, DecisionFunction, Iteration, MetricSet, UtilityFunction,
                             UtilityProfile, WeightedReward)
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.methods import get_method, register_method
    from hrcopt.strategies import get_strategy, register_strategy


__getattr__ = lazy_attributes(__name__, _LAZY, globals())


def decision_function(method: str = "pief", strategy: str = "spe", utility: UtilityFunction | None = None,
                      tie_break: Any = "first") -> DecisionFunction:
    """d_{M,S} (Eq. 6) from a method name ('pief', 'normal-form', ...), a strategy name
    ('spe', 'nash', 'dominance', 'pareto', 'stackelberg', ...) and the rule that breaks its
    ties (``"first"``, ``"prefer-wait"``, ``"random"``, a list of action names or a
    :class:`~hrcopt.core.decision.TieBreak`)."""
    from hrcopt.core import DecisionFunction, UtilityFunction
    from hrcopt.methods import get_method
    from hrcopt.strategies import get_strategy

    return DecisionFunction(get_method(method), get_strategy(strategy), utility or UtilityFunction(), tie_break)


__all__ = [
    "Action", "ActionProfile", "Agent", "DecisionFunction", "Iteration", "MetricSet", "UtilityFunction",
    "UtilityProfile", "WeightedReward", "HrcoptError", "HumanModel", "decision_function", "get_method",
    "get_strategy", "register_method", "register_strategy", "__version__",
]

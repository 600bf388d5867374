"""Decision-making strategies S, selectable by name (``get_strategy``)."""

from __future__ import annotations

from hrcopt.core.decision import Solution, Strategy
from hrcopt.core.registry import Registry
from hrcopt.strategies.dominance import Dominance
from hrcopt.strategies.mixed import MixedNash
from hrcopt.strategies.nash import PureNash, SubgamePerfect, best_response
from hrcopt.strategies.pareto import Pareto
from hrcopt.strategies.stackelberg import Stackelberg

STRATEGIES: Registry[type] = Registry("strategy", entries={
    "nash": PureNash,
    "spe": SubgamePerfect,
    "dominance": Dominance,
    "pareto": Pareto,
    "stackelberg": Stackelberg,
    "mixed-nash": MixedNash,
})


def register_strategy(name: str, factory: type, replace: bool = False) -> None:
    """Make a strategy class available by ``name`` (in scenario files and on the command line)."""
    STRATEGIES.register(factory, name, replace)


def get_strategy(name: str | Strategy) -> Strategy:
    if not isinstance(name, str):
        return name
    return STRATEGIES[name]()


__all__ = ["Solution", "Strategy", "get_strategy", "register_strategy", "best_response", "STRATEGIES",
           "PureNash", "SubgamePerfect", "Dominance", "Pareto", "Stackelberg", "MixedNash"]

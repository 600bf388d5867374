"""Decision-making strategies S, selectable by name (``get_strategy``)."""

from __future__ import annotations

from hrcopt.errors import UnknownNameError
from hrcopt.core.decision import Solution, Strategy
from hrcopt.strategies.dominance import Dominance
from hrcopt.strategies.mixed import MixedNash
from hrcopt.strategies.nash import PureNash, SubgamePerfect, best_response
from hrcopt.strategies.pareto import Pareto
from hrcopt.strategies.stackelberg import Stackelberg

STRATEGIES: dict[str, type] = {
    "nash": PureNash,
    "spe": SubgamePerfect,
    "dominance": Dominance,
    "pareto": Pareto,
    "stackelberg": Stackelberg,
    "mixed-nash": MixedNash,
}


def register_strategy(name: str, factory: type) -> None:
    """Make a strategy class available by ``name`` (in scenario files and on the command line)."""
    STRATEGIES[name] = factory


def get_strategy(name: str | Strategy) -> Strategy:
    if not isinstance(name, str):
        return name
    try:
        return STRATEGIES[name]()
    except KeyError:
        raise UnknownNameError(f"unknown strategy {name!r}; expected one of {', '.join(sorted(STRATEGIES))}") from None


__all__ = ["Solution", "Strategy", "get_strategy", "register_strategy", "best_response", "STRATEGIES",
           "PureNash", "SubgamePerfect", "Dominance", "Pareto", "Stackelberg", "MixedNash"]

"""Decision-making strategies S, selectable by name (``get_strategy``). The registry names each
built-in strategy by where it lives; its module is imported when the strategy is first looked
up (or one of the names below first asked for): a decision under ``spe`` does not load the
others."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrcopt.core.decision import Solution, Strategy
from hrcopt.core.registry import Registry
from hrcopt.lazy import lazy_attributes

STRATEGIES: Registry[type] = Registry("strategy", lazy={
    "nash": "hrcopt.strategies.nash:PureNash",
    "spe": "hrcopt.strategies.nash:SubgamePerfect",
    "dominance": "hrcopt.strategies.dominance:Dominance",
    "pareto": "hrcopt.strategies.pareto:Pareto",
    "stackelberg": "hrcopt.strategies.stackelberg:Stackelberg",
    "mixed-nash": "hrcopt.strategies.mixed:MixedNash",
})

#: The names this package offers besides the registry's: each built-in strategy's class, and
#: best_response, from their modules.
_LAZY = {where.partition(":")[2]: where.partition(":")[0] for where in STRATEGIES.lazy().values()}
_LAZY["best_response"] = "hrcopt.strategies.nash"

if TYPE_CHECKING:  # pragma: no cover
    from hrcopt.strategies.dominance import Dominance
    from hrcopt.strategies.mixed import MixedNash
    from hrcopt.strategies.nash import PureNash, SubgamePerfect, best_response
    from hrcopt.strategies.pareto import Pareto
    from hrcopt.strategies.stackelberg import Stackelberg


__getattr__ = lazy_attributes(__name__, _LAZY, globals())


def register_strategy(name: str, factory: type, replace: bool = False) -> None:
    """Make a strategy class available by ``name`` (in scenario files and on the command line)."""
    STRATEGIES.register(factory, name, replace)


def get_strategy(name: str | Strategy) -> Strategy:
    if not isinstance(name, str):
        return name
    return STRATEGIES[name]()


__all__ = ["Solution", "Strategy", "get_strategy", "register_strategy", "best_response", "STRATEGIES",
           "PureNash", "SubgamePerfect", "Dominance", "Pareto", "Stackelberg", "MixedNash"]

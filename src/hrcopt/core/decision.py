"""The decision function d_{M,S} (Eq. 6): (A)_opt^k = d_{M,S}((U)_A^k).

It ties a decision-making method M (how the iteration is modelled: a game tree, a normal-form
game...) and a strategy S (how actions are chosen from utilities: Nash, dominance, ...) to the
utility profile computed by f_u (Eq. 7). Method and strategy are any objects with
``build(iteration, utilities)`` and ``solve(game, given)``; ``hrcopt.decision_function`` picks
them by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hrcopt.core.utility import Iteration, MetricSet, UtilityFunction


@dataclass(frozen=True)
class DecisionFunction:
    """d_{M,S}: ``decide(iteration, metrics, given)`` builds (U)_A^k = f_u(...) for the metric
    set, models it with the method, and returns the strategy's Solution, whose ``profile`` is
    (A)_opt^k. ``given`` holds actions already observed (the human's move in the assembly task)."""

    method: Any
    strategy: Any
    utility: UtilityFunction = field(default_factory=UtilityFunction)

    def game(self, iteration: Iteration, metrics: MetricSet) -> Any:
        """The method's model of the iteration, with the utilities of ``metrics`` at its leaves."""
        return self.method.build(iteration, self.utility.utility_profile(iteration, metrics))

    def decide(self, iteration: Iteration, metrics: MetricSet, given: Mapping[str, str] | None = None) -> Any:
        """(A)_opt^k = d_{M,S}((U)_A^k) (Eq. 6)."""
        return self.strategy.solve(self.game(iteration, metrics), given)

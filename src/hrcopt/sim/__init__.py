"""Simulation over the task protocol (Sec. 5.4): the paired Monte Carlo engine, the exact
evaluator, the optimal and adaptive robots, for any task. (The paper's study of the assembly
task, its points and sweeps, is the task's own: :mod:`hrcopt.tasks.assembly`.) The names below
are imported from their modules when first asked for: the exact evaluator does not load the
Monte Carlo engine."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrcopt.lazy import lazy_attributes

_LAZY = {
    "PlayedGames": "engine", "paired_games": "engine", "play_games": "engine", "reference_games": "engine",
    "Evaluation": "exact", "Evaluations": "exact", "evaluate": "exact", "evaluate_batch": "exact",
    "evaluate_tables": "exact", "PointResult": "result",
}

if TYPE_CHECKING:  # pragma: no cover
    from hrcopt.sim.engine import PlayedGames, paired_games, play_games, reference_games
    from hrcopt.sim.exact import Evaluation, Evaluations, evaluate, evaluate_batch, evaluate_tables
    from hrcopt.sim.result import PointResult


__getattr__ = lazy_attributes(__name__, {name: f"hrcopt.sim.{module}" for name, module in _LAZY.items()}, globals())


__all__ = ["Evaluation", "Evaluations", "PlayedGames", "PointResult", "evaluate", "evaluate_batch", "evaluate_tables", "paired_games",
           "play_games", "reference_games"]

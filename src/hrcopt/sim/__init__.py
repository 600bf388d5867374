"""Simulation over the task protocol (Sec. 5.4): the paired Monte Carlo engine, the exact
evaluator, the optimal and adaptive robots, and the paper's study of the assembly task (its
points, sweeps over the grid, in-process or on Dask).

``hrcopt.sim.sweep`` imports dask lazily: its names below are loaded on first use."""

from hrcopt.sim.engine import PlayedGames, paired_games, play_games, reference_games
from hrcopt.sim.exact import Evaluation, evaluate, evaluate_batch
from hrcopt.sim.points import (
    case_policy,
    case_reactions,
    exact_batch,
    exact_error_ratio,
    exact_error_ratio_std,
    exact_point,
    exact_time,
    simulate_config,
    simulate_point,
)
from hrcopt.sim.result import PointResult
from hrcopt.tasks.assembly.simulation import ReactionPolicy

_LAZY = {"run_sweep": "hrcopt.sim.sweep", "paper_configurations": "hrcopt.sim.sweep", "Configuration": "hrcopt.sim.sweep"}

__all__ = [
    "Evaluation", "PlayedGames", "PointResult", "ReactionPolicy", "case_policy", "case_reactions", "evaluate",
    "evaluate_batch", "exact_batch", "exact_error_ratio", "exact_error_ratio_std", "exact_point", "exact_time",
    "paired_games", "play_games", "reference_games", "simulate_config", "simulate_point", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hrcopt.sim' has no attribute {name!r}")

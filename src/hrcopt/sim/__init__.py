"""Simulation of the assembly task (Sec. 5.4): robot policies, the paired Monte Carlo engine,
the exact evaluator and sweeps over the paper's grid.

``hrcopt.sim.engine`` and ``hrcopt.sim.sweep`` import numba and dask lazily: their names
below are loaded on first use."""

from hrcopt.sim.exact import exact_batch, exact_error_ratio, exact_error_ratio_std, exact_point, exact_time
from hrcopt.sim.policy import ReactionPolicy, board_transitions, case_policy, case_reactions
from hrcopt.sim.result import PointResult

_LAZY = {
    "simulate_point": "hrcopt.sim.engine", "simulate_config": "hrcopt.sim.engine", "play_game": "hrcopt.sim.engine",
    "reference_point": "hrcopt.sim.engine", "run_sweep": "hrcopt.sim.sweep", "paper_configurations": "hrcopt.sim.sweep",
    "Configuration": "hrcopt.sim.sweep",
}

__all__ = [
    "PointResult", "ReactionPolicy", "board_transitions", "case_policy", "case_reactions",
    "exact_batch", "exact_error_ratio", "exact_error_ratio_std", "exact_point", "exact_time", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hrcopt.sim' has no attribute {name!r}")

"""Simulation of the assembly task (Sec. 5.4): robot policies, the paired Monte Carlo engine,
the exact evaluator and sweeps over the paper's grid."""

from hrcopt.sim.exact import exact_batch, exact_error_ratio, exact_point, exact_time
from hrcopt.sim.policy import ReactionPolicy, board_transitions, case_policy, case_reactions
from hrcopt.sim.result import PointResult

__all__ = [
    "PointResult", "ReactionPolicy", "board_transitions", "case_policy", "case_reactions",
    "exact_batch", "exact_error_ratio", "exact_point", "exact_time",
]

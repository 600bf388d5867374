"""The assembly task of Sec. 5 (Camelot Jr.): a human (or two) and a robot build an N-cube
puzzle, and the paper's study of it.

* :mod:`~hrcopt.tasks.assembly.rules`: the actions (Eq. 10, 11), their durations, Table 2;
* :mod:`~hrcopt.tasks.assembly.task`: the puzzle's state and dynamics (the core task protocol),
  for one human (:class:`AssemblyTask`) or two (:class:`AssemblyTeamTask`);
* :mod:`~hrcopt.tasks.assembly.human`: the human of Sec. 5.4.1 (:class:`HumanModel`, I1 and
  I2) and the grid of 65 humans of Sec. 5.4.3 (:func:`paper_grid`);
* :mod:`~hrcopt.tasks.assembly.robot`: the paper's robot (d_{M,S} under C1, C2, C3 or any metric
  set) and the replay of a recorded session (Table 3);
* :mod:`~hrcopt.tasks.assembly.simulation`, :mod:`~hrcopt.tasks.assembly.exact`: reaction tables
  and the compiled kernel and closed form that specialise the generic simulation and exact
  evaluation for the paper's robots;
* the paper's experiment (Sec. 5.4): its points (:mod:`~hrcopt.tasks.assembly.points`), sweeps
  (:mod:`~hrcopt.tasks.assembly.sweep`), the optimal robot as a reaction table
  (:mod:`~hrcopt.tasks.assembly.optimal`), the comparison with it
  (:mod:`~hrcopt.tasks.assembly.compare`) and the Bayes-adaptive grid
  (:mod:`~hrcopt.tasks.assembly.bayes_grid`); their names load on first use.

The task never changes from C1 to C2 to C3: only the metric set does
(:func:`hrcopt.metrics.get_metric_set`).
"""

from hrcopt.lazy import lazy_attributes
from hrcopt.metrics import C1, C2, C3
from hrcopt.tasks.assembly.human import HumanModel, paper_grid
from hrcopt.tasks.assembly.robot import AssemblyRobot, PlayedIteration, RobotDecision, replay, robot
from hrcopt.tasks.assembly.rules import (
    HUMAN_ACTIONS,
    HUMAN_DESCRIPTIONS,
    MODEL_SET,
    PAPER_METRIC_SETS,
    REFERENCE_SET,
    ROBOT_ACTIONS,
    ROBOT_DESCRIPTIONS,
    STUDY_SET,
    AssemblyConstraint,
    Durations,
    parse_durations,
)
from hrcopt.tasks.assembly.simulation import ReactionPolicy
from hrcopt.tasks.assembly.task import CORRECTIONS, AssemblyTask, AssemblyTeamTask, Board, check_cubes

_POINTS = ("PAPER_CUBES", "PAPER_RATIOS", "assembly_table", "case_policy", "case_reactions", "exact_batch", "exact_error_ratio",
           "exact_error_ratio_std", "exact_point", "exact_time", "simulate_config", "simulate_point")
_LAZY = {
    **{name: "hrcopt.tasks.assembly.points" for name in _POINTS},
    "optimal_assembly_policy": "hrcopt.tasks.assembly.optimal",
    **{name: "hrcopt.tasks.assembly.sweep" for name in ("Configuration", "SweepResult", "paper_configurations", "run_sweep")},
    **{name: "hrcopt.tasks.assembly.compare" for name in ("Comparison", "compare_config", "compare_grid", "headline")},
}

__all__ = [
    "C1", "C2", "C3", "CORRECTIONS", "HUMAN_ACTIONS", "HUMAN_DESCRIPTIONS", "MODEL_SET", "PAPER_METRIC_SETS", "REFERENCE_SET",
    "ROBOT_ACTIONS", "ROBOT_DESCRIPTIONS", "STUDY_SET",
    "AssemblyConstraint", "AssemblyRobot", "AssemblyTask", "AssemblyTeamTask", "Board", "Durations", "HumanModel",
    "PlayedIteration", "ReactionPolicy", "RobotDecision", "check_cubes", "paper_grid", "parse_durations", "replay", "robot",
    *_LAZY,
]


__getattr__ = lazy_attributes(__name__, _LAZY, globals())

"""The assembly task of Sec. 5 (Camelot Jr.): a human (or two) and a robot build an N-cube
puzzle.

* :mod:`~hrcopt.tasks.assembly.rules`: the actions (Eq. 10, 11), their durations, Table 2;
* :mod:`~hrcopt.tasks.assembly.task`: the puzzle's state and dynamics (the core task protocol),
  for one human (:class:`AssemblyTask`) or two (:class:`AssemblyTeamTask`);
* :mod:`~hrcopt.tasks.assembly.robot`: the paper's robot (d_{M,S} under C1, C2, C3 or any metric
  set) and the replay of a recorded session (Table 3);
* :mod:`~hrcopt.tasks.assembly.simulation`: reaction tables and the compiled kernel that
  specialises the generic simulation for the paper's robots.

The task never changes from C1 to C2 to C3: only the metric set does
(:func:`hrcopt.metrics.get_metric_set`).
"""

from hrcopt.metrics import C1, C2, C3
from hrcopt.tasks.assembly.robot import AssemblyRobot, PlayedIteration, RobotDecision, replay, robot
from hrcopt.tasks.assembly.rules import (
    HUMAN_DESCRIPTIONS,
    ROBOT_ACTIONS,
    ROBOT_DESCRIPTIONS,
    AssemblyConstraint,
    Durations,
    parse_durations,
)
from hrcopt.tasks.assembly.task import CORRECTIONS, AssemblyTask, AssemblyTeamTask, Board, check_cubes

__all__ = [
    "C1", "C2", "C3", "CORRECTIONS", "HUMAN_DESCRIPTIONS", "ROBOT_ACTIONS", "ROBOT_DESCRIPTIONS", "AssemblyConstraint",
    "AssemblyRobot", "AssemblyTask", "AssemblyTeamTask", "Board", "Durations", "PlayedIteration", "RobotDecision",
    "check_cubes", "parse_durations", "replay", "robot",
]

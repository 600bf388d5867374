"""The optimal robot of the assembly task (:func:`hrcopt.sim.optimal.optimal_robot`, the Bellman
method of Eq. 8) as a reaction table ``[placed, wrong, h]``, for the paper's study and its fast
paths."""

from __future__ import annotations

from collections.abc import Mapping

from hrcopt.core.utility import MetricSet
from hrcopt.sim.optimal import OptimalRobot, optimal_robot
from hrcopt.tasks.assembly.human import HumanModel
from hrcopt.tasks.assembly.points import assembly_table
from hrcopt.tasks.assembly.rules import Durations
from hrcopt.tasks.assembly.simulation import ReactionPolicy
from hrcopt.tasks.assembly.task import AssemblyTask

__all__ = ["optimal_assembly_policy"]


def optimal_assembly_policy(cubes: int, durations: Durations, model: HumanModel,
                            objective: MetricSet | str | Mapping[str, float] | None = None,
                            correction: str = "immediate") -> tuple[ReactionPolicy, OptimalRobot]:
    """The optimal robot of the assembly task as a reaction table ``[placed, wrong, h]`` (for
    the paper's study and its fast paths), with the robot itself."""
    task = AssemblyTask(durations, cubes, correction)
    best = optimal_robot(task, objective, {"human": model}, assembly_table(cubes, durations, correction))
    return ReactionPolicy.from_slots(best.table, best.policy, "optimal"), best

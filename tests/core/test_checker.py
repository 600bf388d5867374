"""The task checker (in the spirit of Gymnasium's env checker) on the paper's task and on a
user's mistakes."""

from __future__ import annotations

import pytest

from hrcopt.errors import HrcoptError
from hrcopt.metrics import C1, C2
from hrcopt.tasks.assembly import AssemblyTask, Durations

FIG4 = Durations((20, 0, 20), (60, 0, 60))


def test_checker_accepts_the_paper_task_and_names_a_users_mistakes():
    from hrcopt.core import Action, Agent, Iteration, MetricSet, WeightedReward
    from hrcopt.core.checker import check_iteration, iteration_problems

    task = AssemblyTask(FIG4)
    for metrics in (C1, C2):
        assert iteration_problems(task.iteration(), metrics) == []

    class HalfProgress:
        def task_progress(self, profile, agent):
            return 0.5 if profile.actions[agent] == "go" else 0.0

    class Broken:
        def reward(self, profile, agent, progress, iteration):
            return float("nan")

    agents = (Agent("h", "human", (Action("go", 0.0), Action("stay", 0.0))), Agent("r", "robot", (Action("go", 1.0),)))
    iteration = Iteration(agents, HalfProgress(), 1.0)
    problems = iteration_problems(iteration, MetricSet("bad", (WeightedReward(("x",), Broken()),)))
    assert any("is 0.5; expected -1, 0 or 1" in p for p in problems)
    assert any("nan" in p for p in problems)
    assert any("must last > 0 s" in p for p in problems)
    with pytest.raises(HrcoptError, match="problem"):
        check_iteration(iteration, MetricSet("bad", (WeightedReward(("x",), Broken()),)))




def test_a_metric_set_reading_quantities_the_iteration_lacks_is_one_clear_problem():
    """C3 reads Eq. 15's t_C1 and t_C2: without an iteration that carries them the checker says
    so once, naming them and where they come from; with the robot's iteration C3 is accepted."""
    from hrcopt.core.checker import check_metric_set, metric_set_problems
    from hrcopt.tasks.assembly import HumanModel
    from hrcopt.metrics import C3
    from hrcopt.tasks.decisions import FrameworkRobot

    task = AssemblyTask(FIG4)
    problems = metric_set_problems(task, C3)
    assert len(problems) == 1 and "reads t_C1, t_C2" in problems[0] and "FrameworkRobot" in problems[0]
    with pytest.raises(HrcoptError, match="reads t_C1, t_C2"):
        check_metric_set(task, C3)
    robot = FrameworkRobot(C3, humans={"human": HumanModel(0.8, 0.1)})
    iteration = robot.iteration(task.initial_state())
    assert set(iteration.quantities) == {"t_C1", "t_C2"}
    check_metric_set(task, C3, iteration)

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


# -- the checks that always run on a task written in Python --------------------------------------
def _tray(progress_of_pick):
    """A Python task (docs/tasks.md's tray, reduced): an operator picks, idles or drops a part, then
    an arm picks or waits; the operator's pick has G = ``progress_of_pick``."""
    from dataclasses import dataclass, field

    from hrcopt.core import Action, Agent, Iteration

    @dataclass(frozen=True)
    class Progress:
        def task_progress(self, profile, agent):
            action = profile.actions[agent]
            if action == "drop":
                return -1.0
            if action == "pick":
                return progress_of_pick if agent == 0 else 1.0
            return 0.0

    @dataclass(frozen=True)
    class Tray:
        task: object = field(compare=False, repr=False)
        parts: int = 0

        @property
        def complete(self):
            return self.parts >= 2

        def iteration(self):
            return Iteration(self.task.agents, Progress(), 40.0, "sequential", state=self)

        def legal_actions(self, agent):
            return self.task.agents[agent].action_names

        def apply(self, agent, action):
            return Tray(self.task, self.parts + 1) if action == "pick" else self

    class TrayTask:
        name, order, metric_sets, behaviour = "tray", "sequential", {}, {}
        agents = (Agent("operator", "human", (Action("pick", 10.0, units=1.0), Action("idle", 5.0), Action("drop", 10.0))),
                  Agent("arm", "robot", (Action("pick", 30.0, units=1.0), Action("wait", 0.0))))

        def initial_state(self):
            return Tray(self)

    return TrayTask()


def test_a_python_task_giving_G_2_is_refused_by_the_robot_tabulate_and_the_evaluator():
    """G = 2 is outside Table 2's scale: before, a robot, tabulate and the exact evaluator ran such
    a task (a wrong time); now each raises the checker's message, as a scenario file does."""
    from hrcopt.core import Turn, by_agent, play_task, replay
    from hrcopt.humans import ActionDistribution
    from hrcopt.methods.tabular import tabulate
    from hrcopt.sim.exact import evaluate
    from hrcopt.tasks.decisions import FrameworkRobot

    message = r"G of operator's 'pick' at .* is 2.0; expected -1, 0 or 1"
    task = _tray(2.0)
    with pytest.raises(HrcoptError, match=message):
        FrameworkRobot(C1).action(Turn.begin(task.initial_state()).play("idle"))
    with pytest.raises(HrcoptError, match=message):
        tabulate(task)
    with pytest.raises(HrcoptError, match=message):
        play_task(task, by_agent({"operator": replay({"operator": ["pick", "pick"]}), "arm": FrameworkRobot(C1)}))
    # on Table 2's scale the same task is evaluated: C1's arm picks after every move (30 s); the
    # task ends at 2 parts, at once when the operator places the second: E[T from 1 part] =
    # 0.6 x 10 + 0.3 x 35 + 0.1 x 40 = 20.5, E[T] = 0.6 x 40 + 0.3 x (35 + 20.5) + 0.1 x (40 + 20.5)
    sound = tabulate(_tray(1.0))
    operator = ActionDistribution({"pick": 0.6, "idle": 0.3, "drop": 0.1})
    p = sound.chance_probabilities(lambda state, agent: operator.action_probabilities(state, agent))
    assert evaluate(sound, p, sound.policy_from(FrameworkRobot(C1))).mean == pytest.approx(46.7, abs=1e-9)
    from hrcopt.scenario import parse_scenario

    with pytest.raises(HrcoptError, match="expected a task progress G of -1, 0 or 1"):  # a file says the same
        parse_scenario({"scenario": {"name": "x", "order": "sequential", "iteration_time": 40, "metrics": "m",
                                     "method": "pief", "strategy": "spe"},
                        "metric_sets": {"m": {"terms": []}},
                        "agents": [{"name": "operator", "kind": "human", "actions": [{"name": "pick", "duration": 10, "progress": 2}]},
                                   {"name": "arm", "kind": "robot", "actions": [{"name": "wait", "duration": 0, "progress": 0}]}]},
                       "x.toml")

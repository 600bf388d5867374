"""The Bayes-adaptive robot's population experiment: nobody beats the optimum that knows the
human, the robots compared are the learners, the optima and the metric sets the caller names,
and a gain is claimed only where the brackets separate."""

from __future__ import annotations

import numpy as np

from hrcopt.humans.bayesian import DirichletHuman
from hrcopt.metrics import get_metric_set
from hrcopt.sim.bayes_adaptive import BayesAdaptiveRobot, PolicyValue
from hrcopt.sim.bayes_population import compare_on_population, gain_established, gain_message
from hrcopt.tasks.assembly import AssemblyTask, Durations

COARSE = 0.05


def assembly(cubes: int, ratio: float = 5.0, passes: float = 0.0, correction: str = "immediate") -> AssemblyTask:
    return AssemblyTask(Durations.from_ratio(ratio).with_passes(human=passes), cubes, correction)


def test_deferred_corrections_and_the_comparison_on_humans():
    robot = BayesAdaptiveRobot(assembly(3, 4.0, 0.0, "deferred"), DirichletHuman((2.0, 1.0, 1.5)), horizon=20, resolution=COARSE)
    bayes, pm = robot.population_values()
    assert bayes.value <= pm.value + 1e-9
    comparison = compare_on_population(robot, 40, np.random.default_rng(1), {"cubes": 3}, {"C3": get_metric_set("C3")})
    rows = {r["robot"]: r for r in comparison.summary()}
    oracle = comparison.per_human["optimal (knows the human)"]
    for name, values in comparison.per_human.items():
        assert np.all(values >= oracle - 1e-6), name  # nobody beats the optimum that knows the human
    assert rows["optimal (knows the human)"]["regret"] == 0.0 and rows["bayes-adaptive"]["cubes"] == 3
    assert set(rows) == {"bayes-adaptive", "posterior-mean", "C3 (knows the human)", "C3 (population mean)",
                         "optimal (population mean)", "optimal (knows the human)"}


def test_a_gain_is_established_only_where_the_brackets_separate():
    bayes, pm = PolicyValue("bayes-adaptive", 95.0, 94.0, 96.0), PolicyValue("posterior-mean", 100.0, 99.0, 101.0)
    assert gain_established(bayes, pm) and gain_message(bayes, pm) == "gain of the Bayes-adaptive robot 5.0000 s (5.000 %)"
    wide = PolicyValue("bayes-adaptive", 95.0, 90.0, 99.5)
    assert not gain_established(wide, pm)
    assert gain_message(wide, pm) == ("warning: no gain established: the Bayes-adaptive robot's bracket [90.00, 99.50] s is not "
                                      "below the posterior-mean robot's [99.00, 101.00] s (true values 95.00 and 100.00 s)")

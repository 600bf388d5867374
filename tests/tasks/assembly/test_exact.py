"""The closed form of the paper's robots' games (mean, std, Eq. 17's error ratio) equals the
generic exact evaluator (the absorbing Markov chain of the task in array form)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.sim.exact import evaluate
from hrcopt.tasks.assembly.points import assembly_table, case_policy
from hrcopt.tasks.assembly import Durations
from hrcopt.tasks.assembly.exact import progressive_statistics

MODELS = paper_grid() + (HumanModel(0.013, 0.007), HumanModel(0.37, 0.21), HumanModel(0.91, 0.0), HumanModel(0.0, 0.03))


@pytest.mark.parametrize("cubes, durations", [(2, Durations.from_ratio(1)), (3, Durations.from_ratio(3)),
                                              (5, Durations.from_ratio(5)),
                                              (4, Durations((20, 20, 20), (60, 20, 60)))])
@pytest.mark.parametrize("case", ["C1", "C2", "C3"])
def test_closed_form_equals_the_generic_evaluator(cubes, durations, case):
    table = assembly_table(cubes, durations)
    policies = [case_policy(case, cubes, durations, m) for m in MODELS]
    answers = [pol.progressive_reactions[0] for pol in policies]
    mean, std, ratio = progressive_statistics(cubes, np.tile(durations.human, (len(MODELS), 1)),
                                              np.tile(durations.robot, (len(MODELS), 1)),
                                              np.array([m.as_array() for m in MODELS]), answers)
    for k, (model, policy) in enumerate(zip(MODELS, policies)):
        exact = evaluate(table, table.chance_probabilities(model.action_probabilities), policy.slots(table), error_ratio=True)
        assert mean[k] == pytest.approx(exact.mean, rel=1e-12)
        assert std[k] == pytest.approx(exact.std, rel=1e-9, abs=1e-9)
        assert ratio[k] == pytest.approx(exact.error_ratio, abs=2e-12)  # both sums stop below 1e-12 of mass


def test_a_point_does_not_depend_on_the_points_beside_it():
    d = Durations.from_ratio(2)
    models = list(paper_grid())
    p = np.array([m.as_array() for m in models])
    together = progressive_statistics(4, np.tile(d.human, (65, 1)), np.tile(d.robot, (65, 1)), p, [1] * 65)
    for k in (0, 17, 64):
        alone = progressive_statistics(4, np.array([d.human]), np.array([d.robot]), p[k:k + 1], [1])
        assert all(a[0] == t[k] for a, t in zip(alone, together))

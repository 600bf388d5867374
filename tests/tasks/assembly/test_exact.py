"""The closed form of the paper's robots' games (mean, std, Eq. 17's error ratio) equals the
generic exact evaluator (the absorbing Markov chain of the task in array form)."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.sim.exact import evaluate, evaluate_batch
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


def _spy(monkeypatch):
    """Count the points the generic path of hrcopt.sim.exact computes."""
    from hrcopt.sim import exact

    generic = exact._generic
    counted: list[int] = []

    def counting(table, p, policies, *args):
        counted.append(len(p))
        return generic(table, p, policies, *args)

    monkeypatch.setattr(exact, "_generic", counting)
    return generic, counted


@pytest.mark.parametrize("case", ["C1", "C3"])
def test_the_generic_evaluator_takes_the_closed_form_for_a_progressive_policy(monkeypatch, case):
    generic, counted = _spy(monkeypatch)
    d, model = Durations.from_ratio(3), HumanModel(0.37, 0.21)
    table = assembly_table(4, d)
    p, slots = table.chance_probabilities(model.action_probabilities), case_policy(case, 4, d, model).slots(table)
    special = evaluate(table, p, slots, error_ratio=True)
    assert counted == []  # no point went through the linear systems
    ref = generic(table, p[None], slots[None], ("time_to_completion",), True, 1e-12, np.arange(1))[0]
    assert special.mean == pytest.approx(ref.mean, abs=1e-9) and special.std == pytest.approx(ref.std, abs=1e-9)
    assert special.iterations == pytest.approx(ref.iterations, abs=1e-9)
    assert special.error_ratio == pytest.approx(ref.error_ratio, abs=1e-9)
    assert special.measures == {"time_to_completion": special.mean}


def test_the_generic_evaluator_keeps_the_generic_path_where_the_closed_form_does_not_hold(monkeypatch):
    from hrcopt.tasks.assembly import ReactionPolicy

    generic, counted = _spy(monkeypatch)
    d, model = Durations.from_ratio(3), HumanModel(0.37, 0.21)
    table = assembly_table(4, d)
    p = table.chance_probabilities(model.action_probabilities)
    progressive = case_policy("C1", 4, d).slots(table)
    idle = ReactionPolicy.from_reactions({"g": "g", "w": "w", "b": "c"}, 4, "idle after w").slots(table)  # w not answered by g
    mixed = ReactionPolicy(np.array([[[0, 0, 2], [0, 0, 2]]] * 2 + [[[1, 0, 2], [1, 0, 2]]] * 2), "g by board").slots(table)
    other = p.copy()  # a human whose probabilities depend on the board: not i.i.d.
    other[table.root[1]] = other[table.root[1]][[1, 0, 2]]
    careless = HumanModel(0.005, 0.01)  # I3 = 0.985 > MAX_I3
    batch_p = np.stack([p, p, p, other, table.chance_probabilities(careless.action_probabilities), p])
    batch = np.stack([idle, mixed, progressive, progressive, progressive, progressive])
    results = evaluate_batch(table, batch_p, batch, error_ratio=True)
    assert counted == [4]  # the four points the closed form does not cover, in one call
    assert table.task.exact_statistics(table, batch_p, batch, False, 1e-12)[0].tolist() == [2, 5]
    ref = generic(table, batch_p, batch, ("time_to_completion",), True, 1e-12, np.arange(6))
    for a, b in zip(results, ref):
        assert (a.mean, a.std, a.error_ratio) == pytest.approx((b.mean, b.std, b.error_ratio), abs=1e-9)
    assert evaluate(table, p, idle, measures=("time_to_completion", "number_of_human_errors")).measures  # other measures: generic
    assert counted[-1] == 1

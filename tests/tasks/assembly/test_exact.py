"""The closed form of the paper's robots' games (mean, std, Eq. 17's error ratio) equals the
generic exact evaluator (the absorbing Markov chain of the task in array form), and the generic
evaluator takes it for the assembly task's progressive robots, many tables in one call."""

from __future__ import annotations

import numpy as np
import pytest

from hrcopt.errors import InvalidGameError
from hrcopt.metrics import C1
from hrcopt.methods.tabular import tabulate
from hrcopt.sim import exact
from hrcopt.sim.exact import evaluate, evaluate_batch, evaluate_tables
from hrcopt.tasks.assembly import AssemblyTask, Durations, HumanModel, ReactionPolicy, paper_grid
from hrcopt.tasks.assembly.exact import progressive_iterations, progressive_statistics
from hrcopt.tasks.assembly.points import assembly_table, case_policy
from hrcopt.tasks.assembly.task import AssemblyTeamTask
from hrcopt.tasks.decisions import FrameworkRobot

MODELS = paper_grid() + (HumanModel(0.013, 0.007), HumanModel(0.37, 0.21), HumanModel(0.91, 0.0), HumanModel(0.0, 0.03))


def generic(table, p, policies, error_ratio=True):
    """The generic path of the exact evaluator alone (the linear systems), one Evaluation a point."""
    p, policies = exact._batch(table, p, policies)
    return exact._generic(table, p, policies, ("time_to_completion",), error_ratio, 1e-12, np.arange(len(p))).points()


@pytest.mark.parametrize("cubes, durations", [(2, Durations.from_ratio(1)), (3, Durations.from_ratio(3)),
                                              (5, Durations.from_ratio(5)),
                                              (4, Durations((20, 20, 20), (60, 20, 60)))])
@pytest.mark.parametrize("case", ["C1", "C2", "C3"])
def test_closed_form_equals_the_generic_evaluator(cubes, durations, case):
    table = assembly_table(cubes, durations)
    policies = [case_policy(case, cubes, durations, m) for m in MODELS]
    answers = [pol.progressive_reactions[0] for pol in policies]
    probabilities = np.array([m.as_array() for m in MODELS])
    mean, std, ratio = progressive_statistics(cubes, np.tile(durations.human, (len(MODELS), 1)),
                                              np.tile(durations.robot, (len(MODELS), 1)), probabilities, answers)
    iterations = progressive_iterations(cubes, probabilities, answers)
    for k, (model, policy) in enumerate(zip(MODELS, policies)):
        (ref,) = generic(table, table.chance_probabilities(model.action_probabilities), policy.slots(table))
        assert mean[k] == pytest.approx(ref.mean, rel=1e-12)
        assert std[k] == pytest.approx(ref.std, rel=1e-9, abs=1e-9)
        assert ratio[k] == pytest.approx(ref.error_ratio, abs=2e-12)  # both sums stop below 1e-12 of mass
        assert iterations[k] == pytest.approx(ref.iterations, rel=1e-12)


def test_a_point_does_not_depend_on_the_points_beside_it():
    d = Durations.from_ratio(2)
    models = list(paper_grid())
    p = np.array([m.as_array() for m in models])
    together = progressive_statistics(4, np.tile(d.human, (65, 1)), np.tile(d.robot, (65, 1)), p, [1] * 65)
    for k in (0, 17, 64):
        alone = progressive_statistics(4, np.array([d.human]), np.array([d.robot]), p[k:k + 1], [1])
        assert all(a[0] == t[k] for a, t in zip(alone, together))


def _spy(monkeypatch):
    """Count the points the generic path of hrcopt.sim.exact computes, and the calls of the
    assembly task's specialisation."""
    counted: list[int] = []
    calls: list[int] = []
    real, special = exact._generic, AssemblyTask.exact_statistics

    def counting(table, p, *args):
        counted.append(len(p))
        return real(table, p, *args)

    def hook(jobs, error_ratio, tol):
        calls.append(len(jobs))
        return special(jobs, error_ratio, tol)

    monkeypatch.setattr(exact, "_generic", counting)
    monkeypatch.setattr(AssemblyTask, "exact_statistics", staticmethod(hook))
    return counted, calls


@pytest.mark.parametrize("case", ["C1", "C3"])
def test_the_generic_evaluator_takes_the_closed_form_for_a_progressive_policy(monkeypatch, case):
    d, model = Durations.from_ratio(3), HumanModel(0.37, 0.21)
    table = assembly_table(4, d)
    p, slots = table.chance_probabilities(model.action_probabilities), case_policy(case, 4, d, model).slots(table)
    (ref,) = generic(table, p, slots)
    counted, calls = _spy(monkeypatch)
    special = evaluate(table, p, slots, error_ratio=True)
    assert counted == [] and calls == [1]  # no point went through the linear systems
    assert special.mean == pytest.approx(ref.mean, abs=1e-9) and special.std == pytest.approx(ref.std, abs=1e-9)
    assert special.iterations == pytest.approx(ref.iterations, abs=1e-9)
    assert special.error_ratio == pytest.approx(ref.error_ratio, abs=1e-9)
    assert special.measures == {"time_to_completion": special.mean}


def test_the_generic_evaluator_keeps_the_generic_path_where_the_closed_form_does_not_hold(monkeypatch):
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
    ref = generic(table, batch_p, batch)
    assert AssemblyTask.exact_statistics([(table, batch_p, batch)], [False], 1e-12)[0][0].tolist() == [2, 5]
    counted, _ = _spy(monkeypatch)
    results = evaluate_batch(table, batch_p, batch, error_ratio=True)
    assert counted == [4]  # the four points the closed form does not cover, in one call
    for a, b in zip(results, ref):
        assert (a.mean, a.std, a.iterations, a.error_ratio) == pytest.approx((b.mean, b.std, b.iterations, b.error_ratio), abs=1e-9)
    assert evaluate(table, p, idle, measures=("time_to_completion", "number_of_human_errors")).measures  # other measures: generic
    assert counted[-1] == 1


def test_many_tables_go_to_the_closed_form_in_one_call(monkeypatch):
    # the paper's grid of one ratio (four puzzle sizes), C3 and C1 on each table, a team's task
    # and the real puzzle's task (no b on the last slot) beside them: the assembly task's
    # specialisation is called once for all the assembly tables, the others take the generic
    # path; each batch gets what it gets alone, its error ratio where asked
    d = Durations.from_ratio(4)
    models = paper_grid()[::5]
    jobs, flags = [], []
    for cubes in (2, 3, 4, 5):
        table = assembly_table(cubes, d)
        p = np.stack([table.chance_probabilities(m.action_probabilities) for m in models])
        for case in ("C3", "C1"):
            jobs.append((table, p, np.stack([case_policy(case, cubes, d, m).slots(table) for m in models])))
            flags.append(case == "C3")
    for task in (AssemblyTeamTask(d, cubes=2), AssemblyTask(d, 3, last_slot_errors=False)):
        table = tabulate(task)
        p = table.chance_probabilities(models[3].action_probabilities)
        jobs.append((table, p, table.policy_from(FrameworkRobot(C1))))
        flags.append(True)
    refs = [generic(table, p, policies) for table, p, policies in jobs]
    counted, calls = _spy(monkeypatch)
    results = evaluate_tables(jobs, error_ratio=flags)
    assert calls == [len(jobs)]  # one call of the specialisation (a team's task is an AssemblyTask too)
    assert counted == [1, 1]  # the team's and the real puzzle's tasks: the generic path
    for (table, p, policies), result, ref, flag in zip(jobs, results, refs, flags):
        assert len(result.mean) == len(ref)
        for b, r in enumerate(ref):
            assert (result.mean[b], result.std[b], result.iterations[b]) == pytest.approx((r.mean, r.std, r.iterations), rel=1e-12, abs=1e-9)
            if flag:
                assert result.error_ratio[b] == pytest.approx(r.error_ratio, abs=2e-12)
        assert (result.error_ratio is None) == (not flag)
    with pytest.raises(InvalidGameError, match="2 flags for 10 batches"):
        evaluate_tables(jobs, error_ratio=[True, False])

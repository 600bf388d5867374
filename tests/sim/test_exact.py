"""The exact evaluator against theory and the paper's exact headline values (Sec. 5.4.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hrcopt.errors import InvalidGameError
from hrcopt.tasks.assembly import HumanModel
from hrcopt.tasks.assembly import ReactionPolicy, case_policy, exact_error_ratio, exact_point, exact_time
from hrcopt.sim.engine import UniformStream, as_generator, play_games
from hrcopt.tasks.assembly.points import assembly_table
from hrcopt.tasks.assembly import Durations


def test_headline_time_improvements_are_exact():
    # Figure 7 (4 cubes, 1:5) and Figure S2 (3 cubes, 1:3): a human who always does g.
    # C3 = C2: the human places every cube (4 x 15 s); C1: (15 + 75) + (15 + 75) = 180 s.
    p = exact_point(4, Durations.from_ratio(5), HumanModel(1.0, 0.0))
    assert (p.c3_mean, p.c1_mean) == pytest.approx((60.0, 180.0))
    assert p.time_improvement == pytest.approx(200 / 3)  # 66.67 %
    q = exact_point(3, Durations.from_ratio(3), HumanModel(1.0, 0.0))
    assert (q.c3_mean, q.c1_mean) == pytest.approx((45.0, 75.0))
    assert q.time_improvement == pytest.approx(40.0)
    assert p.c3_min is None and p.c1_max is None and p.games is None


@pytest.mark.parametrize("cubes,ratio,i1,i2", [(2, 2, 0.3, 0.4), (5, 3, 0.1, 0.2), (4, 1.5, 0.6, 0.1), (3, 5, 0.0, 0.7)])
def test_c2_moments_match_the_closed_form(cubes, ratio, i1, i2):
    # Under C2 (g->w, w->g, b->c) every non-b iteration places exactly one cube: T is the sum of
    # `cubes` i.i.d. slot times, each a g or w cost plus Geometric(I1+I2) failures of b costs.
    d = Durations.from_ratio(ratio)
    model = HumanModel(i1, i2)
    c2 = case_policy("C2", cubes, d)
    p = i1 + i2
    qg, qw, i3 = i1 / p, i2 / p, 1 - p
    cg, cw, cb = 15.0, 15.0 * ratio, 15.0 + 15.0 * ratio
    mean = cubes * (qg * cg + qw * cw + cb * i3 / p)
    var = cubes * (qg * qw * (cg - cw) ** 2 + cb**2 * i3 / p**2)
    m, s = exact_time(cubes, d, model, c2)
    assert m == pytest.approx(mean, rel=1e-12)
    assert s == pytest.approx(math.sqrt(var), rel=1e-10)


def test_always_waiting_human_under_c1_is_deterministic():
    # I2 = 1: every iteration is w -> robot g; the robot places all cubes.
    m, s = exact_time(4, Durations.from_ratio(2), HumanModel(0.0, 1.0), case_policy("C1", 4, Durations.from_ratio(2)))
    assert (m, s) == pytest.approx((4 * 30.0, 0.0), abs=1e-9)


def test_error_ratio_matches_the_negative_binomial_series():
    # I1 = 0 (C3 = C1): 2 cubes need exactly 2 w's; the b's before them are NegBin(2, 0.9).
    d = Durations.from_ratio(1)
    e = np.arange(0, 400)
    pmf = stats.nbinom.pmf(e, 2, 0.9)
    expected = float(np.sum(pmf * e / (e + 2)))
    got = exact_error_ratio(2, d, HumanModel(0.0, 0.9))
    assert got == pytest.approx(expected, abs=1e-12)
    assert exact_point(2, d, HumanModel(0.0, 0.9)).human_error_reduction == pytest.approx((0.1 - expected) / 0.1 * 100)


def test_error_reduction_is_zero_without_errors():
    p = exact_point(3, Durations.from_ratio(3), HumanModel(0.7, 0.3))
    assert p.human_error_reduction == 0.0 and p.error_ratio == 0.0


def test_policy_that_never_finishes_is_rejected():
    # Robot answers w with w and the human only waits: the puzzle is never completed.
    never = ReactionPolicy.from_reactions({"g": "g", "w": "w", "b": "c"}, 3, "lazy")
    with pytest.raises(InvalidGameError, match="never completes"):
        exact_time(3, Durations(), HumanModel(0.0, 1.0), never)


def test_several_tables_are_evaluated_at_once_and_a_failing_point_is_named_by_its_batch():
    from hrcopt.sim.exact import evaluate_batch, evaluate_tables

    d, model = Durations(), HumanModel(0.0, 1.0)
    never = ReactionPolicy.from_reactions({"g": "g", "w": "w", "b": "c"}, 3, "lazy")
    jobs = []
    for cubes, policy in ((2, case_policy("C2", 2, d)), (3, case_policy("C2", 3, d)), (3, never)):
        table = assembly_table(cubes, d)
        jobs.append((table, table.chance_probabilities(model.action_probabilities), policy.slots(table)))
    # the human always waits: C2 answers w by g, so the robot places every cube (45 s each)
    assert [float(e.mean[0]) for e in evaluate_tables(jobs[:2])] == pytest.approx([90.0, 135.0])
    assert evaluate_tables(jobs[:2])[1].points() == evaluate_batch(*jobs[1])
    with pytest.raises(InvalidGameError, match="batch 2, point 0: the policy never completes"):
        evaluate_tables(jobs)


def test_state_dependent_policy_keeps_wrong_cube():
    # A robot that waits after a b leaves the wrong cube: the human's next g cannot complete
    # the puzzle until a later b is corrected. The evaluator's moments agree with sampling
    # (the generic Monte Carlo engine, an independent computation) within 4.5 standard errors.
    table = np.zeros((2, 2, 3), dtype=int)
    table[:, :, 0] = 0  # g -> g
    table[:, :, 1] = 0  # w -> g
    table[:, 0, 2] = 1  # b on a clean board -> wait
    table[:, 1, 2] = 2  # b on a board with a wrong cube -> correct
    pol = ReactionPolicy(table, "patient")
    d, model, n = Durations.from_ratio(2), HumanModel(0.5, 0.2), 200_000
    m, s = exact_time(2, d, model, pol)
    table = assembly_table(2, d, "deferred")
    games = play_games(table, table.chance_probabilities(model.action_probabilities), pol.slots(table),
                       UniformStream(n, as_generator(3)))
    assert any(st.wrong for st in table.states)  # the wrong cube does stay across iterations
    assert abs(games.mean - m) <= 4.5 * s / math.sqrt(n)
    # the std's own standard error: sigma * sqrt((kurtosis - 1) / 4n), kurtosis <= 25 here
    assert abs(games.time.std() - s) <= 4.5 * s * math.sqrt(24 / (4 * n))


# -- properties (hypothesis) -----------------------------------------------------------------
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def points(draw):
    cubes = draw(st.integers(1, 7))
    ratio = draw(st.floats(0.2, 8.0))
    i1 = draw(st.floats(0.0, 1.0))
    i2 = draw(st.floats(0.0, 1.0 - i1))
    if i1 + i2 < 0.05:
        i2 = 0.05
    return cubes, Durations.from_ratio(ratio), HumanModel(i1, min(i2, 1.0 - i1))


@settings(max_examples=60, deadline=None)
@given(points())
def test_c3_is_never_slower_than_c1(point):
    # Sec. 5.4.4.1: "in the worst-case scenario, the efficiency of our method is as the
    # state-of-the-art peers": the exact time improvement is >= 0.
    cubes, d, model = point
    p = exact_point(cubes, d, model)
    assert p.time_improvement >= -1e-9
    # Eq. 17's reduction is >= 0: given the number J of non-b actions used, the errors E have
    # E[E | J] = J I3 / (1 - I3), and x -> x / (x + J) is concave, so E[E / (E + J)] <= I3 (Jensen)
    assert 0.0 <= p.error_ratio <= model.i3 + 1e-12
    assert p.c3_std >= 0 and p.c1_std >= 0


def test_c3_never_slower_on_the_whole_paper_grid():
    from hrcopt.tasks.assembly.sweep import run_sweep

    ex = run_sweep(exact=True, progress=False)
    assert min(p.time_improvement for c in ex.configurations for p in ex[c]) >= -1e-9

"""The paper's simulated results (Sec. 5.4.4, Table S2) reproduced by the Monte Carlo engine
at 10,000 games per point, and by the exact evaluator.

Tolerances are derived from standard deviations, never picked:
* human-error reduction (Eq. 17) = 100 (I3 - R) / I3 with R the mean of 10,000 per-game
  ratios: its standard error is 100 sd(ratio) / (I3 sqrt(n)), sd(ratio) exact.
* time improvement (Eq. 16) = 100 (1 - m3 / m1): by the delta method its standard error is
  100 sqrt(Var(m3) + r^2 Var(m1) - 2 r Cov(m3, m1)) / m1 with r = m3 / m1; the paired
  covariance is bounded by |Cov| <= sd3 sd1, giving the bound 100 (sd3 + r sd1) / (m1 sqrt(n)).
A published cell and ours are two independent estimates: |ours - published| <= z sqrt(2) SE;
the exact value and a published cell: |exact - published| <= z SE. z = 4 (about 180 cells:
a false alarm has probability ~1 %). Skipped (garbled) cells are listed in the data file.
"""

from __future__ import annotations

import math

import pytest

from hrcopt.tasks.assembly import HumanModel
from hrcopt.tasks.assembly.paper import TABLE_S2_COLUMNS, load_table_s2
from hrcopt.tasks.assembly import exact_point
from hrcopt.tasks.assembly.points import exact_error_ratio_std
from hrcopt.tasks.assembly.sweep import paper_configurations, run_sweep
from hrcopt.tasks.assembly import Durations

Z = 4.0
GAMES = 10_000


@pytest.fixture(scope="module")
def sweep():
    configs = paper_configurations(ratios=(1.0, 3.0, 5.0), cubes=(2, 3, 4))
    return run_sweep(configs, games=GAMES, seed=1, progress=False)


def _standard_error(quantity: str, cubes: int, ratio: float, model: HumanModel, n: int = GAMES) -> float:
    d = Durations.from_ratio(ratio)
    ex = exact_point(cubes, d, model)
    if quantity == "human_error_reduction":
        if round(model.i3, 2) == 0:
            return 0.0
        return 100 * exact_error_ratio_std(cubes, d, model) / (model.i3 * math.sqrt(n))
    r = ex.c3_mean / ex.c1_mean
    return 100 * (ex.c3_std + r * ex.c1_std) / (ex.c1_mean * math.sqrt(n))


def test_headline_time_improvements(sweep):
    assert max(p.time_improvement for p in sweep.find(4, 5)) == pytest.approx(66.7, abs=0.05)  # Figure 7
    assert max(p.time_improvement for p in sweep.find(3, 3)) == pytest.approx(40.0, abs=1e-9)  # Figure S2


def test_headline_human_error_reductions(sweep):
    # "up to 50.6 %" (Figure 8) and "up to 27.9 %" (Figure S3) are maxima over 65 noisy
    # estimates: the paper's value must lie within z SE of the exact value at our best point,
    # and ours as well.
    for cubes, ratio, paper in ((2, 1, 50.6), (3, 3, 27.9)):
        points = sweep.find(cubes, ratio)
        best = max(points, key=lambda p: p.human_error_reduction)
        model = HumanModel(best.i1, best.i2)
        se = _standard_error("human_error_reduction", cubes, ratio, model)
        exact = exact_point(cubes, Durations.from_ratio(ratio), model).human_error_reduction
        assert abs(best.human_error_reduction - exact) <= Z * se
        assert abs(paper - exact) <= Z * se, (cubes, ratio, paper, exact, se)


def _cells():
    table = load_table_s2()
    for column, (cubes, ratio, quantity) in TABLE_S2_COLUMNS.items():
        for _, row in table.iterrows():
            value = row[column]
            if not math.isnan(value):
                yield column, cubes, ratio, quantity, float(row["I1"]), float(row["I2"]), float(value)


def test_table_s2_has_the_expected_cells():
    cells = list(_cells())
    assert len(cells) >= 180  # 52 rows x 4 columns minus the skipped cells
    assert {c[0] for c in cells} == set(TABLE_S2_COLUMNS)


def test_every_table_s2_cell_within_sampling_error(sweep):
    failures = []
    for column, cubes, ratio, quantity, i1, i2, published in _cells():
        model = HumanModel(i1, i2)
        ours = {(round(p.i1, 6), round(p.i2, 6)): p for p in sweep.find(cubes, ratio)}[(round(i1, 6), round(i2, 6))]
        se = _standard_error(quantity, cubes, ratio, model)
        mc = getattr(ours, quantity)
        exact = getattr(exact_point(cubes, Durations.from_ratio(ratio), model), quantity)
        if abs(mc - published) > Z * math.sqrt(2) * se + 1e-9 or abs(exact - published) > Z * se + 1e-9:
            failures.append((column, i1, i2, published, round(mc, 3), round(exact, 3), round(se, 3)))
    assert not failures, failures


def test_exact_headlines():
    assert exact_point(4, Durations.from_ratio(5), HumanModel(1, 0)).time_improvement == pytest.approx(66.6667, abs=1e-4)
    assert exact_point(3, Durations.from_ratio(3), HumanModel(1, 0)).time_improvement == pytest.approx(40.0, abs=1e-12)


@pytest.mark.slow
def test_whole_paper_grid_agrees_with_exact():
    # every point of the 24 configurations (1,560 points, 10,000 games each): means of both
    # policies and the Eq. 17 error ratio within z = 5 standard errors of the exact values
    # (4,680 comparisons: a false alarm has probability ~0.3 %)
    full = run_sweep(games=GAMES, seed=1, progress=False)
    exact = run_sweep(exact=True, progress=False)
    z, root_n, bad = 5.0, math.sqrt(GAMES), []
    for config in full.configurations:
        for mc, ex in zip(full[config], exact[config]):
            model = HumanModel(mc.i1, mc.i2)
            sd = exact_error_ratio_std(config.cubes, config.durations, model)
            if (abs(mc.c3_mean - ex.c3_mean) > z * ex.c3_std / root_n + 1e-9
                    or abs(mc.c1_mean - ex.c1_mean) > z * ex.c1_std / root_n + 1e-9
                    or abs(mc.error_ratio - ex.error_ratio) > z * sd / root_n + 1e-12):
                bad.append((config.label, mc.i1, mc.i2))
    assert not bad, bad

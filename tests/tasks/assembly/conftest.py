"""Fixtures of the puzzle's tables and paper tests: a small Monte Carlo sweep (4 cubes, t_r/t_h = 5, 300 games)."""

from __future__ import annotations

import pytest

from hrcopt.tasks.assembly.sweep import paper_configurations, run_sweep


@pytest.fixture(scope="module")
def small():
    return run_sweep(paper_configurations(ratios=(5.0,), cubes=(4,)), games=300, seed=2, progress=False)

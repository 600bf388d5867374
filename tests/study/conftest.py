"""Fixtures of the study tests: a clock moved by hand and a study over a fresh database."""

from __future__ import annotations

import pytest

from hrcopt.study import Study, StudyStore
from tests.study.helpers import PUZZLES, Clock


@pytest.fixture
def clock():
    return Clock()


@pytest.fixture
def study(tmp_path, clock):
    return Study(StudyStore(tmp_path / "study.sqlite"), PUZZLES, clock)

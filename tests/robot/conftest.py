"""Shared fixtures of the robot tests: the shipped puzzles, their boards and synthetic cameras.
The robot tests need OpenCV; without it they say so and skip."""

from __future__ import annotations

import pytest

pytest.importorskip("cv2", reason="the robot's side needs OpenCV: pip install -e '.[robot]'")

from hrcopt.robot.board import BoardLayout  # noqa: E402
from hrcopt.robot.synthetic import SyntheticCamera  # noqa: E402
from hrcopt.study.puzzles import load_puzzles  # noqa: E402

PUZZLES = load_puzzles()


@pytest.fixture(scope="session")
def puzzles():
    return PUZZLES


@pytest.fixture(scope="session")
def layouts():
    return {pid: BoardLayout.from_puzzle(p) for pid, p in PUZZLES.items()}


@pytest.fixture(scope="session")
def cameras(layouts):
    return {pid: SyntheticCamera(layout) for pid, layout in layouts.items()}

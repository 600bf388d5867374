"""The progress bar: on stderr when it is a terminal (or when asked), nothing otherwise."""

from __future__ import annotations

import sys

from hrcopt.progress import ProgressBar


def test_the_bar_shows_only_on_a_terminal_unless_told(monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    assert ProgressBar(3, None).bar is None
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    bar = ProgressBar(3, None)
    assert bar.bar is not None and bar.bar.console.stderr  # stdout stays the command's output
    with bar:
        bar.advance("x")
    assert bar.bar.tasks[0].completed == 1 and bar.bar.tasks[0].total == 3
    assert ProgressBar(3, False).bar is None


"""The progress bar of the runs that take more than a few seconds (the paper's sweep, the
figures, a study's fit): rich, on stderr, and only on a terminal unless told otherwise."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["ProgressBar"]


class ProgressBar:
    """A rich progress bar on stderr, ``title`` before the bar and the last finished item after
    it. ``enabled``: True or False as given, None: only when stderr is a terminal (nothing when
    it is piped or written to a file)."""

    def __init__(self, total: int, enabled: bool | None, title: str = "simulating") -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.bar: Any = None
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn(f"[bold]{title}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                                TextColumn("{task.description}"), console=Console(stderr=True), transient=True)
            self.task = self.bar.add_task("", total=total)

    def __enter__(self) -> ProgressBar:
        if self.bar is not None:
            self.bar.__enter__()
        return self

    def advance(self, label: str) -> None:
        """One item done; ``label`` names it after the bar."""
        if self.bar is not None:
            self.bar.update(self.task, advance=1, description=label)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)

"""Entry point of the ``hrcopt`` console script: every command module registers on ``app``."""

from __future__ import annotations

import sys

from hrcopt.cli import framework  # noqa: F401  (registers decide, tree, replay)
from hrcopt.cli import gutter  # noqa: F401  (registers gutter train)
from hrcopt.cli import study  # noqa: F401  (registers play, serve, study export, study report)
from hrcopt.cli import fitting  # noqa: F401  (registers study fit, study predict, study simulate, bayes)
from hrcopt.cli import sim  # noqa: F401  (registers simulate, reproduce)
from hrcopt.cli import optimize  # noqa: F401  (registers optimize, compare)
from hrcopt.cli import grid  # noqa: F401  (registers study-grid, plot)
from hrcopt.cli import scenario  # noqa: F401  (registers run, scenarios, metrics, export-efg)
from hrcopt.cli import robot  # noqa: F401  (registers board print/render, perceive, robot run/calibrate)
from hrcopt.cli import lab  # noqa: F401  (registers lab scene, lab view, lab run)
from hrcopt.cli.app import app, run_app

__all__ = ["app", "main"]


def main() -> None:
    sys.exit(run_app(sys.argv[1:]))


if __name__ == "__main__":
    main()

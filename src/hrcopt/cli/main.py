"""Entry point of the ``hrcopt`` console script: every command module registers its commands
on ``app`` when it is imported; a run imports the module of the command it runs (``hrcopt
simulate ...``: :mod:`hrcopt.cli.sim` and what it imports), and all of them, in the order of
:data:`COMMAND_MODULES`, when it names no known command (``hrcopt --help``, a mistyped name).

The command's process (:func:`main`) runs OpenBLAS (numpy's linear algebra) on one thread unless
the user says otherwise (:data:`BLAS_THREADS`), collects garbage less often (:data:`GC_THRESHOLD`),
and ends without the interpreter's teardown. This module imports nothing else until a command
runs, so that all three hold from before typer and numpy load."""

from __future__ import annotations

import atexit
import gc
import importlib
import os
import sys

__all__ = ["BLAS_THREADS", "COMMAND_MODULES", "GC_THRESHOLD", "app", "load_commands", "main", "run_app"]

#: The variables OpenBLAS reads its thread count from, in its order, and the count the command
#: sets when none is given: every product hrcopt computes is a few numbers wide (3 x 3 at most),
#: below the size OpenBLAS splits over threads, and the workers of a sweep or a Dask cluster are
#: the parallelism; the threads OpenBLAS starts when numpy loads only spin idle for their
#: timeout (OpenBLAS's default, 2^28 cycles: ~0.1 s of CPU a thread at every start of a command).
BLAS_THREADS = (("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS"), "1")

#: The garbage collector's first threshold in the command's process (Python's: 700 objects). A
#: command's start allocates 30,000-50,000 objects that live until it ends (typer, numpy and
#: hrcopt's modules): at 700 the collector went over them about 80 times during the start (15 ms
#: of CPU of ``hrcopt simulate FILE --exact``) and freed some hundred. A long run still collects,
#: every 50,000 objects: the same work per object, in fewer passes.
GC_THRESHOLD = 50_000

#: The modules of :mod:`hrcopt.cli` and the top-level commands (and groups) each registers.
COMMAND_MODULES = {
    "framework": ("decide", "tree", "replay"),
    "gutter": ("gutter",),
    "study": ("play", "serve", "study"),
    "fitting": ("study", "bayes"),  # study fit, study predict, study simulate
    "sim": ("simulate", "reproduce"),
    "optimize": ("optimize", "compare", "regret"),
    "grid": ("study-grid", "plot"),
    "scenario": ("run", "policy", "scenarios", "metrics", "export-efg"),
    "robot": ("board", "robot", "perceive"),
    "lab": ("lab",),
}


def load_commands(argv: list[str]) -> None:
    """Import the command modules a run of ``hrcopt argv`` needs: those registering the command
    it names (:func:`hrcopt.cli.app.command_name`)."""
    from hrcopt.cli.app import command_name

    name = command_name(argv)
    modules = [m for m, names in COMMAND_MODULES.items() if name in names] or list(COMMAND_MODULES)
    for module in modules:
        importlib.import_module(f"hrcopt.cli.{module}")


def run_app(argv: list[str]) -> int:
    """:func:`hrcopt.cli.app.run_app` with the commands ``argv`` needs loaded."""
    from hrcopt.cli import app as cli_app

    load_commands(argv)
    return cli_app.run_app(argv)


def __getattr__(name: str):  # noqa: ANN202 - ``hrcopt.cli.main.app``: the app with every command
    if name == "app":
        from hrcopt.cli import app as cli_app

        load_commands([])
        return cli_app.app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _end(status: list[int]) -> None:
    """The process's last exit handler: stdout and stderr flushed, then the process ends with
    ``status[0]`` (120 if a stream cannot be flushed, as Python's own exit says) without the
    teardown of its modules, which frees every object one by one (20-28 ms of CPU once numpy,
    typer and a command's modules are loaded) for a process about to end."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream
            status[0] = status[0] or 120
    os._exit(status[0])


def main() -> None:
    """The ``hrcopt`` command: :data:`BLAS_THREADS` set for this process and its children
    before any command imports numpy and :data:`GC_THRESHOLD` for this process, then
    :func:`run_app` on the arguments, and the process's end through :func:`_end`. It is
    registered before any command runs, so it runs last: the handlers registered by the command
    and the libraries it loads (Dask's, multiprocessing's, logging's) run before it, and Python
    joins the threads left running before any handler."""
    names, count = BLAS_THREADS
    if not any(name in os.environ for name in names):
        os.environ[names[0]] = count
    gc.set_threshold(GC_THRESHOLD, *gc.get_threshold()[1:])
    status = [1]  # a run that raises: Python's status after a traceback
    atexit.register(_end, status)
    status[0] = run_app(sys.argv[1:])
    sys.exit(status[0])


if __name__ == "__main__":
    main()

"""The entry point imports the command modules a run needs: the table of which module registers
which command is the registration's own, and a run of one command leaves the others' modules
unloaded; its process runs OpenBLAS on one thread unless told otherwise, collects garbage every
GC_THRESHOLD objects and ends without the teardown."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

from hrcopt.cli import app as app_module
from hrcopt.cli.main import BLAS_THREADS, COMMAND_MODULES, GC_THRESHOLD, load_commands

HANDOVER = str(Path(__file__).resolve().parents[2] / "docs" / "examples" / "handover.toml")


def _module(callback) -> str:
    return callback.__module__.rsplit(".", 1)[1]


def test_the_table_names_the_modules_that_register_each_command():
    load_commands([])
    app = app_module.app
    found = defaultdict(set)
    for info in app.registered_commands:
        found[info.name or info.callback.__name__.replace("_", "-")].add(_module(info.callback))
    for group in app.registered_groups:
        modules = {_module(info.callback) for info in group.typer_instance.registered_commands}
        found[group.name] |= modules
    table = defaultdict(set)
    for module, names in COMMAND_MODULES.items():
        for name in names:
            table[name].add(module)
    assert dict(found) == dict(table)


def test_a_run_of_one_command_imports_its_module_only():
    probe = ("import sys; from hrcopt.cli.main import run_app; code = run_app(sys.argv[1:]); "
             "print(code, sorted(m for m in sys.modules if m.startswith('hrcopt.cli.') and m != 'hrcopt.cli.app'))")
    out = subprocess.run([sys.executable, "-c", probe, "scenarios"], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines()[-1] == "0 ['hrcopt.cli.main', 'hrcopt.cli.scenario']"
    out = subprocess.run([sys.executable, "-c", probe, "-q", "simulat"], capture_output=True, text=True)
    assert "simulate" in out.stderr  # an unknown command: every module loaded, the nearest name suggested
    assert out.stdout.splitlines()[-1].startswith("2 ") and "hrcopt.cli.robot" in out.stdout


#: ``hrcopt ARGS`` as the console script runs it (``main()``); it prints the thread variables as
#: the import of numpy found them.
BLAS_PROBE = ("import os, runpy, sys; sys.argv = ['hrcopt'] + sys.argv[1:]; seen = {{}}\n"
              "class Finder:\n"
              "    def find_spec(self, name, path=None, target=None):\n"
              "        if name == 'numpy' and not seen: seen.update((n, os.environ.get(n)) for n in {names!r})\n"
              "sys.meta_path.insert(0, Finder())\n"
              "try:\n    runpy.run_module('hrcopt.cli.main', run_name='__main__')\n"
              "except SystemExit:\n    pass\n"
              "print(seen)").format(names=BLAS_THREADS[0])


def _blas_seen(**given: str) -> dict:
    env = {**{k: v for k, v in os.environ.items() if k not in BLAS_THREADS[0]}, **given}
    out = subprocess.run([sys.executable, "-c", BLAS_PROBE, "simulate", HANDOVER, "--exact", "--json"],
                         capture_output=True, text=True, env=env, check=True, timeout=120)
    return eval(out.stdout.splitlines()[-1])  # noqa: S307 - the probe's own dict of strings


def test_the_command_runs_openblas_on_one_thread_from_before_numpy_loads():
    assert _blas_seen() == {"OPENBLAS_NUM_THREADS": "1", "GOTO_NUM_THREADS": None, "OMP_NUM_THREADS": None}


def test_a_thread_count_the_user_gives_is_kept():
    assert _blas_seen(OMP_NUM_THREADS="2") == {"OPENBLAS_NUM_THREADS": None, "GOTO_NUM_THREADS": None, "OMP_NUM_THREADS": "2"}


#: ``hrcopt ARGS`` through main(), the run also registering an exit handler, holding an object
#: whose finaliser would print in the teardown, and leaving a thread that prints a moment later.
END_PROBE = ("import atexit, sys, threading, time; import hrcopt.cli.main as m\n"
             "class Held:\n"
             "    def __del__(self): print('torn down', flush=True)\n"
             "def run(argv):\n"
             "    atexit.register(print, 'handler ran')\n"
             "    m.held = Held()\n"
             "    code = run_app(argv)\n"
             "    threading.Thread(target=lambda: (time.sleep(0.2), print('thread done'))).start()\n"
             "    return code\n"
             "run_app, m.run_app = m.run_app, run; sys.argv = ['hrcopt'] + sys.argv[1:]; m.main()")


def test_the_process_ends_after_its_threads_and_exit_handlers_without_the_teardown():
    done = subprocess.run([sys.executable, "-c", END_PROBE, "simulate", HANDOVER, "--exact", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    body, tail = done.stdout.rsplit("}", 1)
    assert '"scenario": "handover"' in body and tail.split() == ["thread", "done", "handler", "ran"]


def test_the_process_ends_with_the_commands_status():
    done = subprocess.run([sys.executable, "-c", END_PROBE, "simulate", HANDOVER, "--games", "0"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr == "hrcopt: error: games must be an integer >= 1, got 0\n", done.stderr
    assert done.stdout.split() == ["thread", "done", "handler", "ran"]


#: ``hrcopt ARGS`` through main(), the run printing the collector's first threshold and how many
#: collections it made, on the last line.
GC_PROBE = ("import gc, sys; import hrcopt.cli.main as m\n"
            "def run(argv):\n"
            "    before = sum(s['collections'] for s in gc.get_stats())\n"
            "    code = run_app(argv)\n"
            "    print(gc.get_threshold()[0], sum(s['collections'] for s in gc.get_stats()) - before)\n"
            "    return code\n"
            "run_app, m.run_app = m.run_app, run; sys.argv = ['hrcopt'] + sys.argv[1:]; m.main()")


def test_the_command_collects_garbage_every_gc_threshold_objects():
    """The scenario command's start (typer, numpy, hrcopt's modules: ~30,000 objects that live
    until the end) makes one collection at most, where Python's 700 made about 80."""
    done = subprocess.run([sys.executable, "-c", GC_PROBE, "simulate", HANDOVER, "--exact", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    threshold, collections = map(int, done.stdout.splitlines()[-1].split())
    assert threshold == GC_THRESHOLD == 50_000 and collections <= 1

"""The entry point imports the command modules a run needs: the table of which module registers
which command is the registration's own, and a run of one command leaves the others' modules
unloaded."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict

from hrcopt.cli import app as app_module
from hrcopt.cli.main import COMMAND_MODULES, load_commands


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

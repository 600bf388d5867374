"""The import contract: the generic layers (core, metrics, methods, strategies, humans, sim,
interop) never import a task package, the study, the robot, the service, the command line, the
reports or the scenario format; they reach a task only through the task protocol and the
registries. The contracts live in pyproject.toml ([tool.importlinter]); import-linter checks them
on the whole import graph (imports inside functions too). And no code but the metric-set registry
and the task that ships them tests a metric set by the names C1, C2, C3."""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import hrcopt

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src" / "hrcopt"
CONFIG = ROOT / "pyproject.toml"

#: Where the names of the paper's metric sets may be written: the registry and the puzzle.
NAMES = ("C1", "C2", "C3")
#: A value that lists names (``"C1,C2,C3,optimal"``, an option's default say), not prose.
LISTED = re.compile(r"[\w.+-]+(,[\w.+-]+)*")
MAY_NAME = ("tasks/assembly/", "metrics/sets.py")

LINT = ("import sys; import importlinter.api; from importlinter.application import use_cases; "
        "sys.exit(0 if use_cases.lint_imports(config_filename=sys.argv[1], cache_dir=None, no_logo=True) else 1)")


def _lint(source_root: Path) -> subprocess.CompletedProcess:
    """import-linter on the package under ``source_root`` (a process of its own, so that the
    package it analyses is the one there)."""
    env = {**os.environ, "PYTHONPATH": str(source_root), "COLUMNS": "200", "NO_COLOR": "1"}
    return subprocess.run([sys.executable, "-c", LINT, str(CONFIG)], capture_output=True, text=True, env=env, timeout=120)


def test_the_tests_check_this_source_tree():
    assert Path(hrcopt.__file__).resolve().is_relative_to(SOURCE), f"hrcopt is imported from {hrcopt.__file__}, not {SOURCE}"


def test_the_generic_layers_keep_the_import_contract():
    run = _lint(SOURCE.parent)
    assert run.returncode == 0, f"the import contract is broken:\n{run.stdout}\n{run.stderr}"
    assert "2 kept, 0 broken" in run.stdout, run.stdout


def test_the_contract_fails_on_a_generic_module_that_imports_the_puzzle(tmp_path):
    """The same contracts on a copy of the package where the generic simulation imports the
    puzzle's experiment (inside a function, as a lazy import would) and the exact evaluator the
    study: both are reported, and the run fails."""
    copy = tmp_path / "src"
    shutil.copytree(SOURCE, copy / "hrcopt", ignore=shutil.ignore_patterns("__pycache__", "data", "static"))
    engine = copy / "hrcopt" / "sim" / "engine.py"
    engine.write_text(engine.read_text() + "\n\ndef _lazy():\n    from hrcopt.tasks.assembly import points\n\n    return points\n")
    exact = copy / "hrcopt" / "sim" / "exact.py"
    exact.write_text(exact.read_text() + "\nimport hrcopt.study.storage  # noqa: E402\n")
    run = _lint(copy)
    assert run.returncode == 1, run.stdout
    assert "hrcopt.sim.engine -> hrcopt.tasks.assembly" in run.stdout and "hrcopt.sim.exact -> hrcopt.study.storage" in run.stdout, run.stdout


def _exported(tree: ast.AST) -> set[int]:
    """The string nodes of ``__all__ = [...]``: names of Python objects, not metric-set names."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            out.update(id(n) for n in ast.walk(node.value) if isinstance(n, ast.Constant))
    return out


def _names(value: str) -> bool:
    """Whether a string literal is a metric set's name, or a comma-separated list naming one."""
    return LISTED.fullmatch(value) is not None and any(n in NAMES for n in value.split(","))


def metric_set_names(root: Path = SOURCE) -> list[str]:
    """Every string literal C1, C2 or C3 (alone or in a list such as ``"C1,optimal"``) in the
    package's code outside the registry and the puzzle (``__all__`` aside), as ``path:line 'name'``."""
    found = []
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root).as_posix()
        if relative.startswith(MAY_NAME[0]) or relative == MAY_NAME[1]:
            continue
        tree = ast.parse(path.read_text(), str(path))
        exported = _exported(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and _names(node.value) and id(node) not in exported:
                found.append(f"{relative}:{node.lineno} {node.value!r}")
    return found


def test_only_the_registry_and_the_puzzle_name_the_paper_metric_sets():
    found = metric_set_names()
    assert not found, "a metric set is tested by name outside metrics/sets.py and tasks/assembly/:\n" + "\n".join(found)


def test_the_name_scan_finds_a_name(tmp_path):
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "x.py").write_text('__all__ = ["C3"]\nCASE = "C3"\n"""C3 in a docstring is prose."""\n')
    (tmp_path / "metrics").mkdir()
    (tmp_path / "metrics" / "sets.py").write_text('C3 = "C3"\n')
    assert metric_set_names(tmp_path) == ["sim/x.py:2 'C3'"]


def test_the_name_scan_finds_an_option_default(tmp_path):
    """A command's option defaulting to a metric set (or a list of them) is a literal the scan
    reports, next to ``__all__`` in the same file and a help text that names the sets in prose."""
    (tmp_path / "cli").mkdir()
    (tmp_path / "cli" / "x.py").write_text(
        'import typer\n__all__ = ["C2", "run"]\n\n'
        'def run(case: str = typer.Option("C2", "--case", help="C1, C2 or C3."),\n'
        '        robots: str = typer.Option("C1,C3,optimal", "--robots", help=", ".join(__all__))) -> None:\n'
        '    """Runs C2."""\n')
    assert metric_set_names(tmp_path) == ["cli/x.py:4 'C2'", "cli/x.py:5 'C1,C3,optimal'"]

"""Shared test helpers."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """Run the real console entry point in a subprocess (as a user would)."""
    return subprocess.run([sys.executable, "-m", "hrcopt.cli.main", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture
def cli():
    def call(*args: str, ok: bool = True) -> subprocess.CompletedProcess:
        result = run_cli(*args)
        if ok:
            assert result.returncode == 0, result.stderr
        return result

    return call


def cli_json(*args: str) -> dict:
    result = run_cli(*args, "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)

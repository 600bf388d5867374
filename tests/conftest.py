"""Shared test helpers."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest


def run_cli(*args: str, input: str | None = None) -> subprocess.CompletedProcess:
    """Run the real console entry point in a subprocess (as a user would); ``input``: what is
    typed on its stdin."""
    return subprocess.run([sys.executable, "-m", "hrcopt.cli.main", *args], capture_output=True, text=True, timeout=300,
                          input=input)


def interruptible_popen(args: list[str], **kwargs) -> subprocess.Popen:
    """``subprocess.Popen(args, **kwargs)`` for a child that Ctrl-C (SIGINT) interrupts as in a
    shell, also when the tests run with Ctrl-C ignored: a shell without job control (a script's
    ``&``) starts its background jobs so, and SIG_IGN passes on to their children, while a
    handler is reset to the default at exec. Python's handler is set around the start (from the
    main thread: no Python code runs in the forked child)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return subprocess.Popen(args, **kwargs)
    finally:
        signal.signal(signal.SIGINT, previous)


def cli_process(*argv: str, stderr=subprocess.PIPE, **kwargs) -> subprocess.Popen:
    """``hrcopt ARGV`` in a child process that Ctrl-C interrupts as in a shell (:func:`interruptible_popen`)."""
    return interruptible_popen([sys.executable, "-m", "hrcopt.cli.main", *argv], stdout=subprocess.PIPE, stderr=stderr,
                               text=True, **kwargs)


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


@pytest.fixture
def make_read_only():
    """A function that makes a file or folder (and everything below it) read-only for everyone,
    root included: permission bits, and for root, who ignores them, the immutable attribute
    (``chattr +i``). Undone after the test."""
    done: list[Path] = []

    def make(path: Path) -> Path:
        path = Path(path)
        for p in [*sorted(path.rglob("*"), reverse=True), path]:
            p.chmod(0o555 if p.is_dir() else 0o444)
        done.append(path)
        if os.geteuid() == 0:
            chattr = shutil.which("chattr")
            result = subprocess.run([chattr, "-R", "+i", str(path)], capture_output=True, text=True) if chattr else None
            if result is None or result.returncode != 0:
                pytest.skip("running as root, who may write anywhere, and the immutable attribute cannot be set here "
                            f"({'no chattr' if result is None else result.stderr.strip()})")
        return path

    yield make
    for path in done:
        if os.geteuid() == 0 and shutil.which("chattr"):
            subprocess.run(["chattr", "-R", "-i", str(path)], capture_output=True)
        for p in [path, *path.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)

"""Shared helpers of the service tests: a real ``hrcopt serve`` on a free loopback port."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx2
import pytest

TOKEN = "experimenter-secret-token"
ADMIN = {"Authorization": f"Bearer {TOKEN}"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(db: Path, port: int, *args: str, token: str | None = TOKEN, stdout=subprocess.DEVNULL) -> subprocess.Popen:  # noqa: ANN001
    """``hrcopt serve`` in a subprocess, once /healthz answers."""
    command = [sys.executable, "-m", "hrcopt.cli.main", "serve", "--port", str(port), "--db", str(db), *args]
    if token is not None:
        command += ["--token", token]
    proc = subprocess.Popen(command, stdout=stdout, stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {proc.stderr.read().decode()}")
        try:
            if httpx2.get(f"http://127.0.0.1:{port}/healthz", timeout=0.5).status_code == 200:
                return proc
        except httpx2.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("server did not start")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


@pytest.fixture
def live_server(tmp_path):
    """A real server (robot answers shown at once): (base URL, database path)."""
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0")
    yield f"http://127.0.0.1:{port}", db
    stop_server(proc)

"""A real server killed with SIGKILL in the middle of a session: after a restart on the same
database every acknowledged turn is there and the session resumes to the end."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time

import httpx
import pytest

TOKEN = "crash-test-token"
ADMIN = {"Authorization": f"Bearer {TOKEN}"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(db, port: int, robot_delay: str = "0") -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "serve", "--port", str(port), "--db", str(db),
                             "--token", TOKEN, "--robot-delay", robot_delay],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {proc.stderr.read().decode()}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=0.5).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("server did not start")


def test_sigkill_mid_session_loses_no_acknowledged_turn_and_the_session_resumes(tmp_path):
    db = tmp_path / "study.sqlite"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = start_server(db, port)
    try:
        assert server.stdout.readline().decode().startswith("hrcopt study service on http://127.0.0.1:")
        r = httpx.post(f"{base}/v1/admin/participants", json={"puzzles": ["puzzle-5"]}, headers=ADMIN)
        key = {"X-Participant-Key": r.json()["access_key"]}
        sid = r.json()["sessions"][0]["id"]
        assert httpx.post(f"{base}/v1/sessions/{sid}/start", headers=key).status_code == 200
        # puzzle-5: red C, blue E, green A, yellow D, purple B. Errors are always corrected,
        # so a stream of wrong moves goes on until the server dies.
        wrong = [("red", "A"), ("blue", "B"), ("green", "C"), ("yellow", "E"), ("purple", "D")]
        acknowledged: list[dict] = []
        stop = threading.Event()

        def participant() -> None:
            with httpx.Client(base_url=base, headers=key, timeout=5) as client:
                k = 1
                while not stop.is_set():
                    cube, slot = wrong[k % len(wrong)]
                    try:
                        r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot})
                    except httpx.HTTPError:
                        return
                    assert r.status_code == 200, r.text
                    acknowledged.append(r.json()["turn"])
                    k += 1

        player = threading.Thread(target=participant)
        player.start()
        time.sleep(1.5)
        server.send_signal(signal.SIGKILL)
        server.wait(10)
        stop.set()
        player.join(10)
        assert len(acknowledged) >= 3, "the session should have been in progress when the server died"
    finally:
        if server.poll() is None:
            server.kill()

    # every acknowledged turn is in the database, as acknowledged
    con = sqlite3.connect(db)
    rows = con.execute("SELECT k, human_action, human_cube, human_slot, robot_action, robot_cube FROM turns WHERE session_id = ? ORDER BY k",
                       (sid,)).fetchall()
    con.close()
    assert len(rows) in (len(acknowledged), len(acknowledged) + 1)  # at most the one turn in flight
    for t, row in zip(acknowledged, rows):
        assert row == (t["k"], "b", t["cube"], t["slot"], "c", t["cube"])

    server = start_server(db, port)
    try:
        state = httpx.post(f"{base}/v1/sessions/{sid}/start", headers=key).json()
        assert state["status"] == "active" and state["resumes"] == 1 and state["next_turn"] == len(rows) + 1
        assert state["board"]["positions"] == []
        k = state["next_turn"]
        for cube, slot in [("red", "C"), ("blue", "E"), ("green", "A"), ("yellow", "D"), ("purple", "B")]:
            r = httpx.post(f"{base}/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot}, headers=key)
            assert r.status_code == 200, r.text
            k += 1
        final = r.json()["state"]
        assert final["status"] == "finished" and len(final["turns"]) == len(rows) + 5
        # measured C2: each corrected error 80 s, then g -> w (40 s) four times and the last g 20 s
        assert final["task_time_s"] == pytest.approx(80 * len(rows) + 4 * 40 + 20)
        rep = httpx.get(f"{base}/v1/admin/report", headers=ADMIN).json()["sessions"][0]
        # deduced C1: same errors, then g -> g places two cubes per iteration: 80, 80, then the last g alone
        assert (rep["measured_total_s"], rep["deduced_total_s"]) == (final["task_time_s"], 80 * len(rows) + 80 + 80 + 20)
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(10)
        except subprocess.TimeoutExpired:
            server.kill()

"""A real server (``hrcopt serve`` in a subprocess): killed with SIGKILL in the middle of a
session, every acknowledged turn is in the database after a restart and the session resumes
to the end; bad input over real HTTP gets a 4xx and the server keeps serving; by default it
listens on 127.0.0.1 only and prints the experimenter token; concurrent retries of a turn
record it once; a token that is too short is refused."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import httpx2
import psutil
import pytest

from tests.service.conftest import ADMIN, free_port, start_server, stop_server


@pytest.mark.slow
def test_sigkill_mid_session_loses_no_acknowledged_turn_and_the_session_resumes(tmp_path):
    db = tmp_path / "study.sqlite"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = start_server(db, port, "--robot-delay", "0", stdout=subprocess.PIPE)
    try:
        assert server.stdout.readline().decode().startswith("hrcopt study service on http://127.0.0.1:")
        r = httpx2.post(f"{base}/v1/admin/participants", json={"puzzles": ["puzzle-5"]}, headers=ADMIN)
        key = {"X-Participant-Key": r.json()["access_key"]}
        sid = r.json()["sessions"][0]["id"]
        assert httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key).status_code == 200
        # puzzle-5: red C, blue E, green A, yellow D, purple B. Errors are always corrected,
        # so a stream of wrong moves goes on until the server dies.
        wrong = [("red", "A"), ("blue", "B"), ("green", "C"), ("yellow", "E"), ("purple", "D")]
        acknowledged: list[dict] = []
        stop = threading.Event()

        def participant() -> None:
            with httpx2.Client(base_url=base, headers=key, timeout=5) as client:
                k = 1
                while not stop.is_set():
                    cube, slot = wrong[k % len(wrong)]
                    try:
                        r = client.post(f"/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot})
                    except httpx2.HTTPError:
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

    server = start_server(db, port, "--robot-delay", "0")
    try:
        state = httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key).json()
        assert state["status"] == "active" and state["resumes"] == 1 and state["next_turn"] == len(rows) + 1
        # the deadline of the interrupted turn is the one set before the crash
        con = sqlite3.connect(db)
        started = con.execute("SELECT human_turn_started_at FROM sessions WHERE id = ?", (sid,)).fetchone()[0]
        con.close()
        assert started == pytest.approx(max(t["committed_at"] for t in map(dict, committed_rows(db, sid))))
        assert state["turn_time_left_s"] < 20.0
        assert state["board"]["positions"] == []
        k = state["next_turn"]
        for cube, slot in [("red", "C"), ("blue", "E"), ("green", "A"), ("yellow", "D"), ("purple", "B")]:
            r = httpx2.post(f"{base}/v1/sessions/{sid}/turns", json={"turn": k, "cube": cube, "slot": slot}, headers=key)
            assert r.status_code == 200, r.text
            k += 1
        final = r.json()["state"]
        assert final["status"] == "finished" and len(final["turns"]) == len(rows) + 5
        # measured C2: each corrected error 80 s, then g -> w (40 s) four times and the last g 20 s
        assert final["task_time_s"] == pytest.approx(80 * len(rows) + 4 * 40 + 20)
        rep = httpx2.get(f"{base}/v1/admin/report", headers=ADMIN).json()["sessions"][0]
        # deduced C1: same errors, then g -> g places two cubes per iteration: 80, 80, then the last g alone
        assert (rep["measured_total_s"], rep["deduced_total_s"]) == (final["task_time_s"], 80 * len(rows) + 80 + 80 + 20)
    finally:
        stop_server(server)


def committed_rows(db, sid: str) -> list:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    rows = con.execute("SELECT committed_at FROM turns WHERE session_id = ?", (sid,)).fetchall()
    con.close()
    return rows


def test_real_server_listens_on_loopback_refuses_bad_input_and_keeps_serving(tmp_path):
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "serve", "--port", str(port), "--db", str(tmp_path / "s.sqlite")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        lines = [proc.stdout.readline().decode() for _ in range(4)]
        token = lines[3].split("experimenter token:")[1].strip()
        assert "#token=" in lines[2]
        assert len(token) >= 20 and f"#token={token}" in lines[2]
        for _ in range(100):
            try:
                httpx2.get(f"{base}/healthz", timeout=0.5)
                break
            except httpx2.HTTPError:
                time.sleep(0.1)
        listening = {c.laddr.ip for c in psutil.Process(proc.pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
        assert listening == {"127.0.0.1"}
        assert httpx2.get(f"{base}/v1/admin/sessions").status_code == 401
        assert httpx2.get(f"{base}/v1/admin/sessions", headers={"Authorization": f"Bearer {token}"}).json() == []
        big = b'{"metrics": "C2", "given": {"human": "g"}, "pad": "' + b"x" * (1 << 20) + b'"}'

        def chunked():
            for _ in range(20):
                yield b"x" * 65536

        with httpx2.Client(base_url=base, timeout=5) as client:
            for content, status in [(big, 413), (chunked(), 413), (b"{oops", 400), (b'{"metrics": "C4", "given": {"human": "g"}}', 422),
                                    (b'{"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 2}}}', 422)]:
                r = client.post("/v1/decide", content=content, headers={"Content-Type": "application/json"})
                assert r.status_code == status and r.json()["detail"]
                ok = client.post("/v1/decide", json={"metrics": "C2", "given": {"human": "b"}})
                assert ok.status_code == 200 and ok.json()["action"] == "c"
        assert proc.poll() is None
    finally:
        stop_server(proc)


def test_concurrent_retries_of_a_turn_record_it_once(live_server):
    base, db = live_server
    r = httpx2.post(f"{base}/v1/admin/participants", json={"puzzles": ["puzzle-5"]}, headers=ADMIN)
    key, sid = {"X-Participant-Key": r.json()["access_key"]}, r.json()["sessions"][0]["id"]
    httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key)
    barrier = threading.Barrier(5)

    def post(body: dict) -> httpx2.Response:
        with httpx2.Client(base_url=base, headers=key, timeout=10) as client:
            barrier.wait()
            return client.post(f"/v1/sessions/{sid}/turns", json=body)

    def five(body: dict) -> list[httpx2.Response]:
        out: list = [None] * 5
        threads = [threading.Thread(target=lambda i=i: out.__setitem__(i, post(body))) for i in range(5)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        return out

    without = five({"pass": True})  # no turn number: refused, nothing recorded
    assert {r.status_code for r in without} == {422} and all("turn: Field required" in r.json()["detail"] for r in without)
    answers = five({"turn": 1, "pass": True})
    assert [r.status_code for r in answers] == [200] * 5
    assert len({json.dumps(r.json()["turn"], sort_keys=True) for r in answers}) == 1
    assert sorted(r.json()["replayed"] for r in answers) == [False] + [True] * 4
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM turns WHERE session_id = ?", (sid,)).fetchone()[0] == 1
    con.close()


def test_a_short_token_is_refused_before_the_server_starts(tmp_path):
    port = free_port()
    out = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "serve", "--port", str(port), "--db", str(tmp_path / "s.sqlite"),
                          "--token", "short-token"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == "hrcopt: error: the experimenter token must have at least 16 characters, got 11; leave it out to get a random one\n"


@pytest.mark.slow
def test_a_25_s_database_lock_keeps_the_time_of_20_quick_moves(tmp_path):
    """Another program holds the write lock for 25 s while 20 participants each move 0.2 s
    into their turn (two worker processes): each gets a 503 within a second with a receipt,
    retries with it every second, and once the lock goes each move is recorded as played (not
    a timed-out pass) with the duration the server measured when it first received it."""
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0", "--workers", "2")
    base = f"http://127.0.0.1:{port}"
    sessions = []
    try:
        with httpx2.Client(base_url=base, timeout=10) as client:
            for _ in range(20):
                doc = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-2"]}, headers=ADMIN).json()
                key, sid = {"X-Participant-Key": doc["access_key"]}, doc["sessions"][0]["id"]
                sessions.append((key, sid))
                assert client.post(f"/v1/sessions/{sid}/start", headers=key).status_code == 200
        reads: list[float] = []  # the server's pace on this machine: 20 reads at once

        def read(key: dict, sid: str) -> None:
            t0 = time.monotonic()
            assert httpx2.get(f"{base}/v1/sessions/{sid}", headers=key).status_code == 200
            reads.append(time.monotonic() - t0)

        readers = [threading.Thread(target=read, args=s) for s in sessions]
        for t in readers:
            t.start()
        for t in readers:
            t.join(30)
        outside = sqlite3.connect(db, isolation_level=None)
        outside.execute("BEGIN IMMEDIATE")
        locked_at = time.monotonic()
        first_answers: list[float] = []
        results: dict[str, httpx2.Response] = {}
        answered: list[float] = []
        sent: dict[str, float] = {}
        errors: list[BaseException] = []

        def participant(key: dict, sid: str) -> None:
            try:
                move(key, sid)
            except BaseException as exc:  # noqa: BLE001 - reported by the test's thread
                errors.append(exc)

        def move(key: dict, sid: str) -> None:
            time.sleep(0.2)
            body = {"turn": 1, "cube": "orange", "slot": "A"}
            with httpx2.Client(base_url=base, timeout=10) as client:
                sent[sid] = time.time()
                for attempt in range(60):
                    t0 = time.monotonic()
                    r = client.post(f"/v1/sessions/{sid}/turns", json=body, headers=key)
                    if attempt == 0:
                        first_answers.append(time.monotonic() - t0)
                    if r.status_code != 503:
                        results[sid] = r
                        answered.append(time.monotonic())
                        return
                    assert r.headers["retry-after"] == "1" and r.headers["content-type"] == "application/json"
                    body["receipt"] = r.json()["receipt"]
                    time.sleep(1.0)

        threads = [threading.Thread(target=participant, args=s) for s in sessions]
        for t in threads:
            t.start()
        time.sleep(max(0.0, 25.0 - (time.monotonic() - locked_at)))
        outside.execute("ROLLBACK")
        released_at = time.monotonic()
        outside.close()
        for t in threads:
            t.join(30)
        assert errors == []
        # a busy answer within a second (beyond what a read takes on this machine), not each after the others' waits
        assert len(first_answers) == len(reads) == 20 and max(first_answers) < 1.0 + max(reads), (sorted(first_answers), reads)
        assert len(results) == 20 and min(answered) >= released_at  # recorded once the lock went, on a retry
        with sqlite3.connect(db) as con:
            rows = {r[0]: r[1:] for r in con.execute("SELECT session_id, human_action, timed_out, human_duration_s, acted_at, "
                                                     "turn_started_at FROM turns")}
        assert len(rows) == 20
        for sid, r in results.items():
            turn = r.json()["turn"]
            assert r.status_code == 200 and (turn["human_action"], turn["cube"], turn["timed_out"]) == ("g", "orange", False)
            action, timed_out, duration, acted_at, started = rows[sid]
            # stamped when the first attempt arrived (25 s before it was recorded), and the duration is from that stamp
            assert sent[sid] <= acted_at < sent[sid] + 1.0 + max(reads), (sid, acted_at - sent[sid])
            assert (action, timed_out) == ("g", 0) and duration == pytest.approx(acted_at - started) and duration < 20
    finally:
        stop_server(proc)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_after_a_clean_stop_the_database_file_alone_is_the_whole_study(tmp_path, workers):
    """SIGTERM checkpoints the WAL into the file: a copy of study.sqlite alone (no -wal) has
    every participant and turn."""
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0", "--workers", workers)
    base = f"http://127.0.0.1:{port}"
    try:
        doc = httpx2.post(f"{base}/v1/admin/participants", json={"puzzles": ["puzzle-2"]}, headers=ADMIN).json()
        key, sid = {"X-Participant-Key": doc["access_key"]}, doc["sessions"][0]["id"]
        httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key)
        assert httpx2.post(f"{base}/v1/sessions/{sid}/turns", json={"turn": 1, "pass": True}, headers=key).status_code == 200
    finally:
        stop_server(proc)
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "study.sqlite").write_bytes(db.read_bytes())  # the file alone, as a lab copies it
    with sqlite3.connect(f"file:{copy / 'study.sqlite'}?mode=ro", uri=True) as con:
        assert con.execute("SELECT id FROM participants").fetchall() == [(doc["id"],)]
        assert con.execute("SELECT session_id, human_action FROM turns").fetchall() == [(sid, "w")]


def test_beyond_loopback_the_server_answers_only_to_its_own_host_names(tmp_path):
    """Bound to every address, a request naming another host (a page of another site reaching
    the server through a name it controls: DNS rebinding) is refused with a JSON 400; the
    address, loopback's names and --allowed-host are answered."""
    import socket as sockets

    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--host", "0.0.0.0", "--allowed-host", "study.lab.example")
    base = f"http://127.0.0.1:{port}"
    try:
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", "study.lab.example", f"{sockets.gethostname()}:{port}"):
            assert httpx2.get(f"{base}/healthz", headers={"Host": host}).status_code == 200, host
        for host in (f"evil.example:{port}", "study.lab.example.evil.example", ""):
            r = httpx2.get(f"{base}/v1/me", headers={"Host": host})
            assert r.status_code == 400 and r.headers["content-type"] == "application/json", host
            assert "is not a name of this server" in r.json()["detail"] and "--allowed-host" in r.json()["detail"]
            assert r.headers["x-frame-options"] == "DENY"
    finally:
        stop_server(proc)


def test_a_request_uvicorn_cannot_parse_gets_a_json_400_with_the_security_headers(live_server):
    import socket as sockets

    base, _ = live_server
    port = int(base.rsplit(":", 1)[1])
    with sockets.create_connection(("127.0.0.1", port), timeout=10) as conn:
        conn.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nA header without a colon\r\n\r\n")
        answer = b""
        while chunk := conn.recv(4096):
            answer += chunk
    head, _, body = answer.partition(b"\r\n\r\n")
    lines = head.decode().split("\r\n")
    headers = dict(line.lower().split(": ", 1) for line in lines[1:])
    assert lines[0] == "HTTP/1.1 400 Bad Request" and headers["content-type"] == "application/json"
    assert headers["x-frame-options"] == "deny" and "frame-ancestors 'none'" in headers["content-security-policy"]
    assert json.loads(body)["detail"].startswith("malformed HTTP request: ")
    assert httpx2.get(f"{base}/healthz").status_code == 200  # and the server goes on

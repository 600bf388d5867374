"""``hrcopt serve --workers N``: several processes on one port give the library's answers, every
turn acknowledged under them is in the database, a worker that dies is replaced, and SIGTERM
stops them all; the checks of the number of workers and of the port."""

from __future__ import annotations

import json
import socket
import sqlite3
import subprocess
import sys
import threading

import httpx2
import psutil
import pytest

from hrcopt.errors import HrcoptError
from hrcopt.metrics import get_metric_set
from hrcopt.service.workers import MAX_FAST_FAILURES, MAX_RESTART_BACKOFF_S, RESTART_BACKOFF_S, check_workers, listening_sockets
from hrcopt.tasks import get_task
from hrcopt.tasks.decisions import decide

from tests.service.conftest import ADMIN, free_port, start_server, stop_server


def test_a_server_process_leaves_its_objects_out_of_the_collections():
    """After settle_collector, what the process holds (the application) is frozen: a collection
    walks none of it, and the youngest generation waits for 7,000 new objects. In a child
    process: the test run's own collector stays as it is."""
    script = (
        "import gc, json\n"
        "from hrcopt.service.app import create_app\n"
        "from hrcopt.service.workers import GC_THRESHOLDS, settle_collector\n"
        "import sys; app = create_app(sys.argv[1])\n"
        "before = len(gc.get_objects())\n"
        "settle_collector()\n"
        "print(json.dumps([before, len(gc.get_objects()), gc.get_freeze_count(), gc.get_threshold(), list(GC_THRESHOLDS)]))\n"
    )
    out = subprocess.run([sys.executable, "-c", script, ":memory:"], capture_output=True, text=True, check=True, timeout=60)
    before, after, frozen, thresholds, expected = json.loads(out.stdout)
    assert before > 10_000 and after < 100 and frozen >= before - 100
    assert thresholds == expected == [7000, 10, 10]


@pytest.mark.parametrize("bad", [0, -1, True, 1.5, "2"])
def test_a_number_of_workers_below_one_or_not_whole_is_refused(bad):
    with pytest.raises(HrcoptError, match=r"--workers must be a whole number of server processes, 1 or more, got"):
        check_workers(bad)
    assert check_workers(3) == 3


def test_the_workers_sockets_refuse_a_port_another_server_holds():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(HrcoptError, match=f"--port {port}: the port is already in use"):
            listening_sockets("127.0.0.1", port, 2)
    sockets = listening_sockets("127.0.0.1", port, 2)  # free now: two sockets on the one port
    try:
        assert {s.getsockname()[1] for s in sockets} == {port}
        with pytest.raises(HrcoptError, match="in use"):  # nor can a second server join them
            listening_sockets("127.0.0.1", port, 2)
    finally:
        for s in sockets:
            s.close()


def test_a_worker_that_keeps_failing_to_start_is_restarted_after_its_back_off_without_a_busy_wait():
    """One socket whose worker dies as it starts: started again after RESTART_BACKOFF_S, then
    twice that, then the server stops (status 1) at the MAX_FAST_FAILURES-th failure. While no
    worker is left, the supervisor sleeps through the back-off: it uses a small part of it in
    CPU time (a loop polling waitpid without a child would use all of it). In a child process:
    supervise forks."""
    script = (
        "import json, resource, socket, time\n"
        "from hrcopt.service.workers import supervise\n"
        "def cpu():\n"
        "    r = resource.getrusage(resource.RUSAGE_SELF)\n"
        "    return r.ru_utime + r.ru_stime\n"
        "def serve(sock):\n"
        "    raise RuntimeError('cannot start')\n"
        "s = socket.socket(); s.bind(('127.0.0.1', 0))\n"
        "c, t = cpu(), time.monotonic()\n"
        "status = supervise([s], serve)\n"
        "print(json.dumps([status, time.monotonic() - t, cpu() - c]))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=60)
    status, elapsed, cpu = json.loads(out.stdout)
    back_off = sum(min(RESTART_BACKOFF_S * 2 ** k, MAX_RESTART_BACKOFF_S) for k in range(MAX_FAST_FAILURES - 1))
    assert status == 1 and out.stderr.count("cannot start") == MAX_FAST_FAILURES
    assert f"in {RESTART_BACKOFF_S:g} s" in out.stderr and f"in {2 * RESTART_BACKOFF_S:g} s" in out.stderr
    assert elapsed >= back_off and cpu < back_off / 4, (elapsed, cpu)


def expected(metrics: str, human: str) -> dict:
    task = get_task("assembly")
    d = decide(task, get_metric_set(metrics, task), {"human": human})
    return {"action": d.action, "utilities": d.utilities, "alternatives": list(d.alternatives)}


def test_two_workers_answer_as_the_library_and_every_acknowledged_turn_is_in_the_database(tmp_path):
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0", "--workers", "2")
    base = f"http://127.0.0.1:{port}"
    try:
        workers = psutil.Process(proc.pid).children()
        assert len(workers) == 2
        # new connections each time: the kernel spreads them over both workers
        for metrics in ("C1", "C2"):
            for human in ("g", "w", "b"):
                for _ in range(4):
                    r = httpx2.post(f"{base}/v1/decide", json={"metrics": metrics, "given": {"human": human}})
                    assert r.status_code == 200 and r.headers["x-frame-options"] == "DENY"
                    doc = r.json()
                    assert {k: doc[k] for k in ("action", "utilities", "alternatives")} == expected(metrics, human)
        r = httpx2.post(f"{base}/v1/decide", content=b"x" * 70_000, headers={"Content-Type": "application/json"})
        assert r.status_code == 413
        # participants playing at once, each on its own connections (so on either worker)
        acknowledged: dict[str, int] = {}
        failures: list[str] = []

        def play(i: int) -> None:
            with httpx2.Client(base_url=base, timeout=10) as client:
                doc = client.post("/v1/admin/participants", json={"puzzles": ["puzzle-5"]}, headers=ADMIN).json()
                key, sid = {"X-Participant-Key": doc["access_key"]}, doc["sessions"][0]["id"]
                state = client.post(f"/v1/sessions/{sid}/start", headers=key).json()
                while state["status"] != "finished":
                    with httpx2.Client(base_url=base, timeout=10) as fresh:  # a new connection per turn
                        r = fresh.post(f"/v1/sessions/{sid}/turns", json={"turn": state["next_turn"], "pass": True}, headers=key)
                    if r.status_code != 200:
                        failures.append(r.text)
                        return
                    acknowledged[sid] = acknowledged.get(sid, 0) + 1
                    state = r.json()["state"]

        threads = [threading.Thread(target=play, args=(i,)) for i in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        assert failures == [] and len(acknowledged) == 6
        # durability: read the file itself while the server still runs (committed, not cached)
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            for sid, n in acknowledged.items():
                assert con.execute("SELECT COUNT(*) FROM turns WHERE session_id = ?", (sid,)).fetchone()[0] == n
                assert con.execute("SELECT status FROM sessions WHERE id = ?", (sid,)).fetchone()[0] == "finished"
        finally:
            con.close()
        # a worker that dies is replaced, on the same port
        workers[0].kill()
        workers[0].wait(10)
        for _ in range(100):
            now = psutil.Process(proc.pid).children()
            if len(now) == 2 and workers[0].pid not in {w.pid for w in now}:
                break
            threading.Event().wait(0.1)
        assert len(psutil.Process(proc.pid).children()) == 2
        for _ in range(10):
            r = httpx2.post(f"{base}/v1/decide", json={"metrics": "C2", "given": {"human": "b"}})
            assert r.status_code == 200 and json.loads(r.content)["action"] == "c"
        workers = psutil.Process(proc.pid).children()
    finally:
        stop_server(proc)
    assert proc.returncode == 0
    for w in workers:  # SIGTERM to the server stopped every worker
        assert not w.is_running() or w.status() == psutil.STATUS_ZOMBIE


def _replaced(proc: subprocess.Popen, dead: int, timeout: float = 20) -> list[psutil.Process]:
    """The two workers once one has replaced worker ``dead``."""
    pause = threading.Event()
    for _ in range(int(timeout / 0.05)):
        assert proc.poll() is None, f"the server stopped: {proc.stderr.read().decode()}"
        now = [w for w in psutil.Process(proc.pid).children() if w.pid != dead and w.status() != psutil.STATUS_ZOMBIE]
        if len(now) == 2:
            return now
        pause.wait(0.05)
    raise AssertionError("no worker replaced the one that died")


@pytest.mark.slow
def test_workers_killed_under_another_programs_write_lock_are_replaced_and_serve_after_it(tmp_path):
    """Another program holds the study's write lock while workers die: fresh ones (under 2 s
    old) killed three times in a row on one socket, then the other socket's; each replacement
    starts under the lock, the server never gives up while a worker serves, and once the lock
    goes a turn is recorded and both sockets answer."""
    db, port = tmp_path / "study.sqlite", free_port()
    proc = start_server(db, port, "--robot-delay", "0", "--workers", "2")
    base = f"http://127.0.0.1:{port}"
    outside = sqlite3.connect(db, isolation_level=None)
    try:
        doc = httpx2.post(f"{base}/v1/admin/participants", json={"puzzles": ["puzzle-5"]}, headers=ADMIN).json()
        key, sid = {"X-Participant-Key": doc["access_key"]}, doc["sessions"][0]["id"]
        outside.execute("BEGIN IMMEDIATE")  # the write lock, held by another program
        workers = psutil.Process(proc.pid).children()
        victim = workers[0]
        for _ in range(3):  # fresh workers of one socket, killed as soon as they are up
            victim.kill()
            victim.wait(10)
            now = _replaced(proc, victim.pid)
            victim = next(w for w in now if w.pid not in {x.pid for x in workers})
            workers = now
        other = next(w for w in workers if w.pid != victim.pid)
        other.kill()
        other.wait(10)
        workers = _replaced(proc, other.pid)
        threading.Event().wait(2.5)  # the replacements have been up longer than a failed start
        assert proc.poll() is None and len(psutil.Process(proc.pid).children()) == 2
        r = httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key)
        assert r.status_code == 503 and r.headers["retry-after"] == "1"  # the lock still held: retry
        outside.execute("ROLLBACK")
        r = httpx2.post(f"{base}/v1/sessions/{sid}/start", headers=key)
        assert r.status_code == 200, r.text
        r = httpx2.post(f"{base}/v1/sessions/{sid}/turns", json={"turn": 1, "pass": True}, headers=key)
        assert r.status_code == 200 and r.json()["turn"]["human_action"] == "w"
        for _ in range(12):  # new connections: both sockets' workers answer
            r = httpx2.post(f"{base}/v1/decide", json={"metrics": "C2", "given": {"human": "b"}})
            assert r.status_code == 200 and r.json()["action"] == "c"
        assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM turns WHERE session_id = ?", (sid,)).fetchone()[0] == 1
    finally:
        outside.close()
        stop_server(proc)
    assert proc.returncode == 0

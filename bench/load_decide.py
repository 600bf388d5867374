"""Load test of the service on loopback: ``POST /v1/decide`` from N concurrent keep-alive
connections, or a study's participants playing turns, for a fixed time; then one JSON line
with throughput, latency percentiles and failures.

Modes:
* ``--rate R`` (default 2000/s): open loop. Requests are scheduled at a constant total rate R
  spread over the connections; latency is measured from the *scheduled* send time, so a server
  that falls behind is charged for the queueing it causes (no coordinated omission).
* ``--rate 0``: closed loop, every connection sends its next request as soon as the answer
  arrives: the maximum throughput. Latency is then ~ connections / throughput (Little's law).
* ``--uncached``: every body is new to the server's answer cache (trailing blanks): each is
  validated in full; its decision inputs are one of four settings.
* ``--distinct``: every body's decision inputs are new too: a C3 decision for a human model
  no request before it had, so the server builds the robot (Eq. 15's
  t_C1, t_C2 and the reactions) for every request: no cache of any kind can answer it.
* ``--study N``: N participants at once, each created through the experimenter API and playing
  the five study puzzles turn after turn through the participant API (a random legal move or a
  pass, the turn numbered as the page does), ``--think`` seconds apart on average (exponential;
  0: back to back); a new participant when one is done. Reports the turn's latency, and after
  the server stopped checks that every acknowledged turn is in the database.

Without ``--url`` it starts ``hrcopt serve`` itself (``--workers`` processes, robot delay 0) on a
free loopback port with a temporary database and stops it at the end. ``--warmup`` seconds of
load come first and are not counted; everything stops by itself after ``--duration`` more.

    python bench/load_decide.py --connections 100 --duration 20 --rate 5000 --uncached --workers 2
    python bench/load_decide.py --study 20 --duration 20 --think 0.5 --workers 2
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from urllib.parse import urlsplit

BODIES = [
    {"metrics": "C2", "given": {"human": "g"}},
    {"metrics": "C2", "given": {"human": "b"}},
    {"metrics": "C1", "given": {"human": "w"}},
    {"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.6, "w": 0.2, "b": 0.2}},
     "parameters": {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}},
]


def distinct_body(n: int) -> dict:
    """The ``n``-th body of ``--distinct``: C3 for the human (g, w, b) = (i / 1000, j / 2000,
    the rest) with i = n mod 500 and j = n div 500 mod 1000: a different model for each n below
    500,000."""
    g, w = (n % 500) / 1000, (n // 500 % 1000) / 2000
    return {"metrics": "C3", "given": {"human": "gwb"[n % 3]},
            "humans": {"human": {"g": g, "w": w, "b": round(1 - g - w, 4)}},
            "parameters": {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}}


def request_bytes(host: str, port: int, body: dict, pad: int = 0) -> bytes:
    data = json.dumps(body).encode() + b" " * pad
    head = (f"POST /v1/decide HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\nConnection: keep-alive\r\n\r\n").encode()
    return head + data


async def read_answer(reader: asyncio.StreamReader) -> tuple[int, bytes]:
    """An HTTP/1.1 answer's status and body (by its Content-Length)."""
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    length = 0
    for line in head.split(b"\r\n"):
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
    return status, await reader.readexactly(length)


async def connection(host: str, port: int, index: int, deadline: float, interval: float, t0: float,
                     latencies: list[float], failures: list[str], uncached: bool = False, counted_from: float = 0.0,
                     distinct: int | None = None) -> None:
    try:
        reader, writer = await asyncio.open_connection(host, port)
    except OSError as exc:
        failures.append(f"connect: {exc}")
        return
    requests = [request_bytes(host, port, b) for b in BODIES]
    k = 0
    next_at = t0
    clock = time.perf_counter  # uvloop's loop.time() has a 1 ms resolution
    try:
        while True:
            if interval:
                now = clock()
                if next_at > now:
                    await asyncio.sleep(next_at - now)
                scheduled = next_at
                next_at += interval
            else:
                scheduled = clock()
            if scheduled >= deadline:
                break
            if distinct is not None:  # connection i sends the models i, i + N, i + 2N, ...: all different
                writer.write(request_bytes(host, port, distinct_body(index + k * distinct)))
            elif uncached:  # trailing blanks make each body new to the server's answer cache (LRU of 1024)
                writer.write(request_bytes(host, port, BODIES[(index + k) % len(BODIES)], (index * 37 + k) % 4096))
            else:
                writer.write(requests[(index + k) % len(requests)])
            k += 1
            status, body = await read_answer(reader)
            if scheduled >= counted_from:  # after the warm-up
                latencies.append(clock() - scheduled)
            if status != 200 or b'"action"' not in body:  # the decision's action (POST /v1/decide)
                failures.append(f"status {status}: {body[:120]!r}")
    except (OSError, asyncio.IncompleteReadError, ValueError) as exc:
        failures.append(f"connection {index}: {type(exc).__name__}: {exc}")
    finally:
        writer.close()


async def run(host: str, port: int, connections: int, duration: float, rate: float, uncached: bool = False,
              warmup: float = 0.0, distinct: bool = False) -> dict:
    interval = connections / rate if rate > 0 else 0.0
    t0 = time.perf_counter() + 0.2
    counted_from = t0 + warmup
    deadline = counted_from + duration
    latencies: list[float] = []
    failures: list[str] = []
    # spread the connections' schedules evenly over one interval
    tasks = []
    for i in range(connections):
        start = t0 + (i / connections) * interval if interval else t0
        tasks.append(connection(host, port, i, deadline, interval, start, latencies, failures, uncached, counted_from,
                                connections if distinct else None))
    await asyncio.gather(*tasks)
    elapsed = max(duration, time.perf_counter() - counted_from)
    latencies.sort()
    return {"mode": "open-loop" if rate > 0 else "closed-loop", "target_rate": rate, "connections": connections, "uncached": uncached,
            "distinct": distinct,
            "warmup_s": warmup, "duration_s": duration, "requests": len(latencies), "throughput_rps": round(len(latencies) / elapsed, 1),
            "p50_ms": pct(latencies, 50), "p90_ms": pct(latencies, 90), "p99_ms": pct(latencies, 99),
            "max_ms": round(1000 * latencies[-1], 3) if latencies else None, "failures": len(failures), "failure_examples": failures[:3]}


def pct(latencies: list[float], p: float) -> float:
    """The ``p``-th percentile of the sorted ``latencies`` (seconds), in milliseconds."""
    return round(1000 * latencies[min(len(latencies) - 1, int(p / 100 * len(latencies)))], 3) if latencies else float("nan")


def _cpu_seconds(proc: subprocess.Popen | None) -> float | None:
    """User + system CPU time of the server, its worker processes included (None without
    psutil or a server of ours)."""
    if proc is None:
        return None
    try:
        import psutil
    except ImportError:
        return None
    total = 0.0
    main = psutil.Process(proc.pid)
    for p in (main, *main.children(recursive=True)):
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


# -- study mode: participants playing sessions through the participant API ---------------------
async def http(reader: asyncio.StreamReader, writer: asyncio.StreamWriter, method: str, path: str, headers: dict,
               body: dict | None = None) -> tuple[int, dict | list | None]:
    """One HTTP/1.1 request on a keep-alive connection: (status, JSON answer)."""
    data = b"" if body is None else json.dumps(body).encode()
    head = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
    writer.write(f"{method} {path} HTTP/1.1\r\nHost: bench\r\n{head}Content-Type: application/json\r\n"
                 f"Content-Length: {len(data)}\r\n\r\n".encode() + data)
    status, raw = await read_answer(reader)
    return status, json.loads(raw) if raw else None


async def participant(host: str, port: int, index: int, token: str, puzzles: list[str], deadline: float, counted_from: float,
                      latencies: list[float], failures: list[str], acknowledged: dict[str, int], think: float) -> None:
    """One simulated participant: created by the experimenter API, then its sessions one after
    the other (start, then turns until the puzzle is complete), a random legal move each turn
    (a pass now and then), each turn numbered as the participant page does; a new participant
    once the protocol is done, until ``deadline``. Every acknowledged new turn is counted in
    ``acknowledged`` (session -> turns), to be found in the database afterwards."""
    import random

    rng = random.Random(index)
    clock = time.perf_counter
    try:
        reader, writer = await asyncio.open_connection(host, port)
    except OSError as exc:
        failures.append(f"connect: {exc}")
        return
    admin = {"Authorization": f"Bearer {token}"}
    try:
        while clock() < deadline:
            status, doc = await http(reader, writer, "POST", "/v1/admin/participants", admin, {"puzzles": puzzles, "seed": index})
            if status != 201:
                failures.append(f"participant: status {status}: {str(doc)[:120]}")
                return
            key = {"X-Participant-Key": doc["access_key"]}
            for session in doc["sessions"]:
                sid = session["id"]
                status, state = await http(reader, writer, "POST", f"/v1/sessions/{sid}/start", key)
                if status != 200:
                    failures.append(f"start: status {status}: {str(state)[:120]}")
                    return
                while state["status"] != "finished" and clock() < deadline:
                    board = state["board"]
                    if rng.random() < 0.1 or not board["free_cubes"] or not board["empty_slots"]:
                        move = {"pass": True}
                    else:
                        move = {"cube": rng.choice(board["free_cubes"]), "slot": rng.choice(board["empty_slots"])}
                    k = state["next_turn"]
                    sent = clock()
                    status, answer = await http(reader, writer, "POST", f"/v1/sessions/{sid}/turns", key, {"turn": k, **move})
                    if sent >= counted_from:
                        latencies.append(clock() - sent)
                    if status != 200:
                        failures.append(f"turn: status {status}: {str(answer)[:120]}")
                        return
                    if not answer["replayed"]:
                        acknowledged[sid] = acknowledged.get(sid, 0) + 1
                    state = answer["state"]
                    if think:  # exponential: the participants do not keep in step
                        await asyncio.sleep(rng.expovariate(1 / think))
                if clock() >= deadline:
                    break
    except (OSError, asyncio.IncompleteReadError, ValueError, KeyError) as exc:
        failures.append(f"participant {index}: {type(exc).__name__}: {exc}")
    finally:
        writer.close()


async def run_study(host: str, port: int, participants: int, duration: float, token: str, warmup: float, think: float) -> dict:
    t0 = time.perf_counter()
    counted_from = t0 + warmup
    deadline = counted_from + duration
    latencies: list[float] = []
    failures: list[str] = []
    acknowledged: dict[str, int] = {}
    puzzles = [f"puzzle-{i}" for i in range(1, 6)]
    await asyncio.gather(*(participant(host, port, i, token, puzzles, deadline, counted_from, latencies, failures, acknowledged, think)
                           for i in range(participants)))
    latencies.sort()
    return {"mode": "study", "participants": participants, "think_s": think, "warmup_s": warmup, "duration_s": duration,
            "turns": len(latencies), "turns_per_s": round(len(latencies) / duration, 1), "turn_p50_ms": pct(latencies, 50),
            "turn_p90_ms": pct(latencies, 90), "turn_p99_ms": pct(latencies, 99),
            "turn_max_ms": round(1000 * latencies[-1], 3) if latencies else None, "failures": len(failures),
            "failure_examples": failures[:3], "acknowledged": acknowledged}


def recorded_turns(db: str, sessions: dict[str, int]) -> int:
    """How many of the acknowledged turns of ``sessions`` the database holds (read after the
    server stopped)."""
    import sqlite3

    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return sum(min(n, con.execute("SELECT COUNT(*) FROM turns WHERE session_id = ?", (sid,)).fetchone()[0])
                   for sid, n in sessions.items())
    finally:
        con.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


TOKEN = "bench-token-of-16-chars"


def start_server(port: int, db: str, workers: int = 1) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "serve", "--host", "127.0.0.1", "--port", str(port),
                             "--db", db, "--token", TOKEN, "--workers", str(workers), "--robot-delay", "0"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for _ in range(200):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=0.5):
                return proc
        except OSError:
            if proc.poll() is not None:
                raise SystemExit(f"the server exited: {proc.stderr.read().decode()}") from None
            time.sleep(0.1)
    proc.kill()
    raise SystemExit("the server did not start within 20 s")


async def measured(work, counted_from: float, cpu) -> tuple[dict, float | None]:  # noqa: ANN001
    """``work``'s result and the server's CPU seconds from ``counted_from`` (the end of the
    warm-up) to its end (``cpu()``: the server's CPU time so far, or None)."""
    async def at_start() -> float | None:
        await asyncio.sleep(max(0.0, counted_from - time.perf_counter()))
        return cpu()

    before, result = await asyncio.gather(at_start(), work)
    after = cpu()
    return result, None if before is None or after is None else after - before


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", help="base URL of a running server on loopback (default: start one)")
    ap.add_argument("--connections", type=int, default=100)
    ap.add_argument("--duration", type=float, default=20.0, help="seconds measured (after the warm-up)")
    ap.add_argument("--warmup", type=float, default=1.0, help="seconds of load before the measured ones (not counted)")
    ap.add_argument("--rate", type=float, default=2000.0, help="total requests/s (open loop); 0: closed loop, as fast as possible")
    ap.add_argument("--uncached", action="store_true", help="make every body new to the server's answer cache (worst case)")
    ap.add_argument("--distinct", action="store_true",
                    help="make every body's decision inputs new (C3 for a human model no request had): no cache helps")
    ap.add_argument("--workers", type=int, default=1, help="server processes of the server the bench starts (hrcopt serve --workers)")
    ap.add_argument("--study", type=int, default=0, metavar="N",
                    help="instead of decisions: N participants at once, each playing sessions turn after turn through the "
                         "participant API; reports the turn's latency and checks every acknowledged turn is in the database")
    ap.add_argument("--think", type=float, default=0.0,
                    help="study mode: mean seconds a participant waits between turns (exponential; 0: none, back to back)")
    ap.add_argument("--token", default=TOKEN, help="study mode with --url: the server's experimenter token")
    args = ap.parse_args()
    if not (1 <= args.connections <= 1000 and 0 < args.duration <= 120 and 0 <= args.warmup <= 30):
        raise SystemExit("--connections must be in 1..1000, --duration in (0, 120] s and --warmup in [0, 30] s")
    if not (1 <= args.workers <= 64 and 0 <= args.study <= 1000 and 0 <= args.think <= 60):
        raise SystemExit(f"--workers must be in 1..64, --study in 0..1000 and --think in [0, 60] s; got {args.workers}, "
                         f"{args.study}, {args.think}")
    proc = None
    tmp = None
    db = None
    if args.url:
        parts = urlsplit(args.url)
        host, port = parts.hostname or "127.0.0.1", parts.port or 80
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise SystemExit("this load test targets loopback only")
    else:
        tmp = tempfile.TemporaryDirectory()
        host, port = "127.0.0.1", free_port()
        db = os.path.join(tmp.name, "bench.sqlite")
        proc = start_server(port, db, args.workers)
    server_cpu = None
    try:
        try:
            import uvloop

            uvloop.install()
        except ImportError:
            pass
        counted_from = time.perf_counter() + 0.2 + args.warmup
        if args.study:
            work = run_study(host, port, args.study, args.duration, args.token, args.warmup + 0.2, args.think)
        else:
            work = run(host, port, args.connections, args.duration, args.rate, args.uncached, args.warmup, args.distinct)
        result, server_cpu = asyncio.run(measured(work, counted_from, lambda: _cpu_seconds(proc)))
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    try:
        if args.study:
            acknowledged = result.pop("acknowledged")
            result["acknowledged_turns"] = sum(acknowledged.values())
            # durability: every turn answered (committed before its answer) is in the database
            result["acknowledged_turns_in_db"] = recorded_turns(db, acknowledged) if db is not None else None
    finally:
        if tmp is not None:
            tmp.cleanup()
    count = result.get("turns", result.get("requests"))
    if server_cpu is not None and count:
        # independent of the other jobs on the machine: the server's own CPU per request
        result["server_cpu_s"] = round(server_cpu, 2)
        result["server_cpu_us_per_request"] = round(1e6 * server_cpu / count, 1)
    result["load_average_after"] = round(os.getloadavg()[0], 2)
    processes = "1 process" if args.workers == 1 else f"{args.workers} worker processes"
    result["server"] = f"started by the bench (hrcopt serve, {processes})" if proc is not None else args.url
    print(json.dumps(result))


if __name__ == "__main__":
    main()
